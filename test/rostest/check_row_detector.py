#!/usr/bin/env python3
"""rostest check of row_detector_node on the replayed fixture bag.

Private parameters: ~image_topic (the camera topic the bag plays), ~crop_row_topic,
~image_dir (fixture images: their count is the expected number of frames), ~min_valid_share
(lowest accepted share of valid detections, [0, 1]), ~timeout (wall-clock seconds to wait),
~golden (golden_rows.yaml), ~golden_key (its section), ~golden_tol_deg, ~golden_tol_px: every
frame's row must be its image's golden row within these tolerances.
"""

import math
import sys
import threading
import unittest

import rospy
import rostest
from bag_row_checks import BagRowChecks
from croprow_ros1.msg import CropRow
from sensor_msgs.msg import Image
from wall_wait import wait_until

FLOAT_FIELDS = ('anchor_x', 'anchor_y', 'bottom_x', 'bottom_y', 'heading_error_rad',
                'heading_error_deg', 'lateral_offset_px', 'lateral_offset_norm',
                'anchor_score', 'line_score', 'confidence')


class RowDetectorBagTest(BagRowChecks, unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_row_detector')
        cls.image_topic = rospy.get_param('~image_topic', '/camera/color/image_raw')
        cls.row_topic = rospy.get_param('~crop_row_topic', 'crop_row')
        cls.read_bag_params(min_valid_share=0.5)
        timeout = float(rospy.get_param('~timeout', 60.0))
        cls.lock = threading.Lock()
        rospy.Subscriber(cls.image_topic, Image, cls._on_image, queue_size=100, buff_size=2 ** 24)
        rospy.Subscriber(cls.row_topic, CropRow, cls._on_row, queue_size=100)
        wait_until(cls.lock, lambda: len(cls.image_stamps) >= cls.expected
                   and len(cls.rows) >= cls.expected, timeout)

    def test_rows_carry_the_camera_frame(self):
        self.assertTrue(self.rows)
        self.assertTrue(all(r.header.frame_id == 'camera_color_optical_frame' for r in self.rows))

    def test_fields_finite_when_valid(self):
        for r in self.rows:
            if not r.valid:
                continue
            for name in FLOAT_FIELDS:
                self.assertTrue(math.isfinite(getattr(r, name)), f'{name} = {getattr(r, name)}')
            self.assertGreaterEqual(r.confidence, 0.0)
            self.assertLessEqual(r.confidence, 1.0)
            self.assertLessEqual(abs(r.lateral_offset_norm), 1.0)
            self.assertAlmostEqual(math.degrees(r.heading_error_rad), r.heading_error_deg, places=3)
            self.assertAlmostEqual(r.lateral_offset_px, r.bottom_x - r.width / 2.0, places=3)


if __name__ == '__main__':
    rostest.rosrun('croprow_ros1', 'row_detector_bag', RowDetectorBagTest, sys.argv)
