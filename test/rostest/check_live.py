#!/usr/bin/env python3
"""rostest check of live tuning (dynamic_reconfigure) and health (/diagnostics) of the nodes.

Against the nodes of live_tuning.test: a valid change takes effect (the controller's follow twist
uses the new speed; the server reports and stores it), an out-of-range or cross-field-invalid
change is rejected and the values in force stay; each node publishes one DiagnosticStatus with its
input rate, latency, valid share, what it runs and (state machine) its state and the reason of its
last transition; a stale input turns the state machine's status to WARN (SAFE_STOP).
"""

import math
import sys
import threading
import time
import unittest

import cv2
import rospy
import rostest
from croprow_ros1.msg import CropRow
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from dynamic_reconfigure.client import Client
from geometry_msgs.msg import Twist
from sensor_msgs.msg import Image
from visualization_msgs.msg import MarkerArray

from croprow_ros1.nodes.ros_image import detection_to_msg, numpy_to_image
from croprow_ros1.perception.detection import RowDetection

NAMES = {'segmentation': 'segmentation: crop_row_mask', 'row_detector': 'row_detector: crop_row',
         'controller': 'controller: follow twist',
         'row_state_machine': 'row_state_machine: cmd_vel'}
ROW = RowDetection.from_points(250.0, 0.0, 270.0, 511.0, confidence=0.8)


class LiveTuningTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_live')
        cls.lock = threading.Lock()
        cls.follow, cls.status, cls.markers = [], {}, []
        rospy.Subscriber('/cmd_vel_follow', Twist, cls._on_follow, queue_size=100)
        rospy.Subscriber('/row_markers', MarkerArray, cls._on_markers, queue_size=100)
        rospy.Subscriber('/diagnostics', DiagnosticArray, cls._on_diag, queue_size=100)
        cls.rows = rospy.Publisher('/crop_row', CropRow, queue_size=10)
        cls.images = rospy.Publisher('/image', Image, queue_size=2)
        cls.bgr = cv2.imread(rospy.get_param('~image'))
        cls.clients = {n: Client(f'/{n}', timeout=60) for n in
                       ('controller', 'row_detector', 'row_state_machine')}

    @classmethod
    def _on_follow(cls, msg):
        with cls.lock:
            cls.follow.append(msg)

    @classmethod
    def _on_markers(cls, msg):
        with cls.lock:
            cls.markers.append(msg)

    @classmethod
    def _on_diag(cls, msg):
        with cls.lock:
            for s in msg.status:
                cls.status[s.name] = (time.monotonic(), s)

    def publish(self, seconds, rate=10.0, images=True):
        """CropRows (and camera frames) at ``rate`` for ``seconds``."""
        end = time.monotonic() + seconds
        k = 0
        while time.monotonic() < end and not rospy.is_shutdown():
            stamp = rospy.Time.now()
            msg = detection_to_msg(ROW)
            msg.header.stamp = stamp
            self.rows.publish(msg)
            if images and k % 2 == 0:
                self.images.publish(numpy_to_image(self.bgr, 'bgr8', msg.header))
            k += 1
            time.sleep(1.0 / rate)

    def last_follow_v(self, seconds=1.5):
        with self.lock:
            self.follow.clear()
        self.publish(seconds, images=False)
        with self.lock:
            self.assertTrue(self.follow, 'no cmd_vel_follow')
            return self.follow[-1].linear.x

    def status_of(self, node, newer_than=0.0, timeout=10.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                got = self.status.get(NAMES[node])
            if got is not None and got[0] > newer_than:
                return got[1], {kv.key: kv.value for kv in got[1].values}
            time.sleep(0.1)
        self.fail(f'no /diagnostics status {NAMES[node]!r}')

    def test_1_controller_speed_is_tuned_live(self):
        c = self.clients['controller']
        self.assertAlmostEqual(self.last_follow_v(), 0.5)
        cfg = c.update_configuration({'v': 0.3})
        self.assertAlmostEqual(cfg['v'], 0.3)
        self.assertAlmostEqual(self.last_follow_v(), 0.3)
        self.assertAlmostEqual(rospy.get_param('/controller/v'), 0.3)

    def test_2_invalid_changes_are_rejected(self):
        c = self.clients['controller']
        c.update_configuration({'v': 0.3})
        cfg = c.update_configuration({'v': 0.9, 'max_v': 0.5})   # v > max_v: cross-field
        self.assertAlmostEqual(cfg['v'], 0.3)
        self.assertAlmostEqual(cfg['max_v'], 1.0)
        self.assertAlmostEqual(self.last_follow_v(), 0.3)
        cfg = c.update_configuration({'p_w_theta': 0.0, 'p_w_offset': 0.0})  # both zero
        self.assertGreater(cfg['p_w_theta'] + cfg['p_w_offset'], 0.0)
        d = self.clients['row_detector']
        cfg = d.update_configuration({'eor_band_start': 0.7})   # > eor_band_end 0.6
        self.assertAlmostEqual(cfg['eor_band_start'], 0.4)
        cfg = d.update_configuration({'anchor_threshold': 55.0, 'eor_alpha': 0.5})
        self.assertEqual((cfg['anchor_threshold'], cfg['eor_alpha']), (55.0, 0.5))
        sm = self.clients['row_state_machine']
        cfg = sm.update_configuration({'min_confidence': 0.5, 'exit_duration': 15.0})
        self.assertEqual((cfg['min_confidence'], cfg['exit_duration']), (0.5, 15.0))
        sm.update_configuration({'min_confidence': 0.0})

    def band_on_ground(self):
        """x (forward, m) of the exit band marker's far and near edges, from the latest markers."""
        with self.lock:
            self.markers.clear()
        self.publish(1.0, images=False)
        with self.lock:
            self.assertTrue(self.markers, 'no row_markers')
            band = [m for m in self.markers[-1].markers if m.id == 1]
        self.assertEqual(len(band), 1, 'no exit band marker')
        xs = [p.x for p in band[0].points]
        return max(xs), min(xs)

    def test_2b_markers_follow_the_detectors_live_exit_band(self):
        far, near = self.band_on_ground()
        d = self.clients['row_detector']
        try:
            d.update_configuration({'eor_band_start': 0.3})   # higher in the image: farther
            time.sleep(0.5)
            far2, near2 = self.band_on_ground()
        finally:
            d.update_configuration({'eor_band_start': 0.4})
        self.assertGreater(far2, far + 0.05)
        self.assertAlmostEqual(near2, near, places=3)   # eor_band_end unchanged

    def test_3_diagnostics_of_every_node(self):
        start = time.monotonic()
        self.publish(3.0)
        for node in NAMES:
            status, _ = self.status_of(node, newer_than=start + 1.0)
            self.assertEqual(status.hardware_id, 'croprow_ros1')
            self.assertEqual(status.level, DiagnosticStatus.OK, f'{node}: {status.message}')
        _, seg = self.status_of('segmentation')
        self.assertEqual(seg['backend'], 'onnx')
        self.assertTrue(seg['model'].endswith('.onnx'))
        self.assertGreater(float(seg['image rate [Hz]']), 2.0)
        self.assertTrue(math.isfinite(float(seg['image latency p50 [ms]'])))
        _, det = self.status_of('row_detector')
        self.assertEqual(det['detector'], 'exg')
        self.assertGreater(float(det['image valid share']), 0.5)
        _, ctl = self.status_of('controller')
        self.assertEqual(ctl['law'], 'p')  # ~law 'plaw', the older name, is read as 'p'
        self.assertGreater(float(ctl['crop_row rate [Hz]']), 5.0)
        self.assertLess(float(ctl['crop_row rate [Hz]']), 15.0)
        self.assertEqual(float(ctl['crop_row valid share']), 1.0)
        self.assertLess(float(ctl['crop_row latency max [ms]']), 1000.0)
        _, sm = self.status_of('row_state_machine')
        self.assertEqual(sm['state'], 'FOLLOWING')
        self.assertIn(sm['last transition reason'], ('row acquired', 'good rows again'))

    def test_4_stale_input_warns_with_the_reason(self):
        self.publish(1.5, images=False)
        stop = time.monotonic()
        time.sleep(2.5)  # > row_timeout (1 s) and > the diagnostics period
        status, values = self.status_of('row_state_machine', newer_than=stop + 1.5)
        self.assertEqual(status.level, DiagnosticStatus.WARN)
        self.assertEqual(values['state'], 'SAFE_STOP')
        self.assertIn('crop_row', values['last transition reason'])
        status, _ = self.status_of('controller', newer_than=stop + 2.1)
        self.assertEqual(status.level, DiagnosticStatus.WARN)
        self.assertIn('no crop_row for', status.message)


if __name__ == '__main__':
    rostest.rosrun('croprow_ros1', 'live_tuning', LiveTuningTest, sys.argv)
