#!/usr/bin/env python3
"""rostest check of row_detector_node on the replayed fixture bag.

Private parameters: ~image_topic (the camera topic the bag plays), ~crop_row_topic,
~image_dir (fixture images: their count is the expected number of frames), ~min_valid_share
(lowest accepted share of valid detections, [0, 1]), ~timeout (wall-clock seconds to wait),
~golden (golden_rows.yaml), ~golden_key (its section), ~golden_tol_deg, ~golden_tol_px: every
frame's row must be its image's golden row within these tolerances.
"""

import math
import os
import sys
import threading
import unittest

import rospy
import rostest
from croprow_ros1.msg import CropRow
from golden_check import golden_mismatches
from sensor_msgs.msg import Image
from wall_wait import wait_until

FLOAT_FIELDS = ('anchor_x', 'anchor_y', 'bottom_x', 'bottom_y', 'heading_error_rad',
                'heading_error_deg', 'lateral_offset_px', 'lateral_offset_norm',
                'anchor_score', 'line_score', 'confidence')


class RowDetectorBagTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_row_detector')
        cls.image_topic = rospy.get_param('~image_topic', '/camera/color/image_raw')
        cls.row_topic = rospy.get_param('~crop_row_topic', 'crop_row')
        image_dir = rospy.get_param('~image_dir')
        cls.expected = len([f for f in os.listdir(image_dir)
                            if f.lower().endswith(('.jpg', '.jpeg', '.png'))])
        cls.image_dir = image_dir
        cls.min_valid_share = float(rospy.get_param('~min_valid_share', 0.5))
        cls.golden = rospy.get_param('~golden')
        cls.golden_key = rospy.get_param('~golden_key')
        cls.tol_deg = float(rospy.get_param('~golden_tol_deg'))
        cls.tol_px = float(rospy.get_param('~golden_tol_px'))
        timeout = float(rospy.get_param('~timeout', 60.0))
        cls.lock = threading.Lock()
        cls.image_stamps, cls.rows = [], []
        rospy.Subscriber(cls.image_topic, Image, cls._on_image, queue_size=100, buff_size=2 ** 24)
        rospy.Subscriber(cls.row_topic, CropRow, cls._on_row, queue_size=100)
        wait_until(cls.lock, lambda: len(cls.image_stamps) >= cls.expected
                   and len(cls.rows) >= cls.expected, timeout)

    @classmethod
    def _on_image(cls, msg):
        with cls.lock:
            cls.image_stamps.append(msg.header.stamp.to_nsec())

    @classmethod
    def _on_row(cls, msg):
        with cls.lock:
            cls.rows.append(msg)

    def test_all_images_replayed(self):
        self.assertEqual(len(self.image_stamps), self.expected,
                         'the bag did not deliver every fixture image')

    def test_one_crop_row_per_image_with_its_stamp(self):
        self.assertEqual(len(self.rows), self.expected)
        self.assertEqual(sorted(r.header.stamp.to_nsec() for r in self.rows),
                         sorted(self.image_stamps))
        self.assertTrue(all(r.header.frame_id == 'camera_color_optical_frame' for r in self.rows))

    def test_scan_space_size(self):
        self.assertTrue(self.rows)
        for r in self.rows:
            self.assertEqual((r.width, r.height), (512, 512))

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

    def test_rows_are_the_golden_rows(self):
        with self.lock:
            bad = golden_mismatches(self.rows, self.image_stamps, self.image_dir, self.golden,
                                    self.golden_key, self.tol_deg, self.tol_px)
        self.assertFalse(bad, 'rows off their golden values:\n' + '\n'.join(bad))

    def test_valid_share(self):
        self.assertTrue(self.rows)
        share = sum(r.valid for r in self.rows) / float(len(self.rows))
        self.assertGreaterEqual(share, self.min_valid_share,
                                f'only {share:.2f} of the detections are valid')


if __name__ == '__main__':
    rostest.rosrun('croprow_ros1', 'row_detector_bag', RowDetectorBagTest, sys.argv)
