#!/usr/bin/env python3
"""rostest check of the full pipeline (croprow_pipeline.launch) on the replayed fixture bag.

Asserts: one CropRow per image with the image's stamp; a valid share >= ~min_valid_share; every
cmd_vel finite and within ~max_v / ~max_omega; row_state reaches FOLLOWING while rows arrive and,
once the bag's images are over (stale input), SAFE_STOP with zero twists from then on.

Private parameters: ~image_topic, ~crop_row_topic, ~cmd_vel_topic, ~row_state_topic,
~image_dir (its image count is the expected number of frames), ~min_valid_share [0, 1],
~max_v [m/s], ~max_omega [rad/s], ~timeout (wall-clock seconds to wait), ~golden
(golden_rows.yaml), ~golden_key, ~golden_tol_deg, ~golden_tol_px: every frame's row must be its
image's golden row within these tolerances.
"""

import math
import sys
import threading
import unittest

import rospy
import rostest
from bag_row_checks import BagRowChecks
from croprow_ros1.msg import CropRow, RowState
from geometry_msgs.msg import Twist
from sensor_msgs.msg import CompressedImage, Image
from wall_wait import wait_until


class PipelineBagTest(BagRowChecks, unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_pipeline')
        get = rospy.get_param
        cls.read_bag_params(min_valid_share=0.75)
        cls.max_v, cls.max_omega = float(get('~max_v', 1.0)), float(get('~max_omega', 2.0))
        timeout = float(get('~timeout', 45.0))
        cls.lock = threading.Lock()
        cls.events = []  # ('cmd', Twist) / ('state', RowState) in arrival order
        image_cls = CompressedImage if get('~compressed', False) else Image
        rospy.Subscriber(get('~image_topic', '/camera/color/image_raw'), image_cls, cls._on_image,
                         queue_size=100, buff_size=2 ** 24)
        rospy.Subscriber(get('~crop_row_topic', '/crop_row'), CropRow, cls._on_row,
                         queue_size=100)
        rospy.Subscriber(get('~cmd_vel_topic', '/cmd_vel'), Twist, cls._on_cmd, queue_size=1000)
        rospy.Subscriber(get('~row_state_topic', '/row_state'), RowState, cls._on_state,
                         queue_size=1000)
        # the settle second also collects more zero twists after the stop
        wait_until(cls.lock, lambda: len(cls.image_stamps) >= cls.expected
                   and len(cls.rows) >= cls.expected and cls._stopped_after_rows() is not None,
                   timeout)

    @classmethod
    def _on_cmd(cls, msg):
        with cls.lock:
            cls.events.append(('cmd', msg))

    @classmethod
    def _on_state(cls, msg):
        with cls.lock:
            cls.events.append(('state', msg))

    @classmethod
    def _stopped_after_rows(cls):
        """Index in events of the first SAFE_STOP row_state after the last CropRow, or None."""
        if len(cls.rows) < cls.expected:
            return None
        last_row = max(i for i, (kind, _) in enumerate(cls.events) if kind == 'row')
        for i in range(last_row + 1, len(cls.events)):
            kind, msg = cls.events[i]
            if kind == 'state' and msg.state == RowState.SAFE_STOP:
                return i
        return None

    def states(self):
        return [m for kind, m in self.events if kind == 'state']

    def test_cmd_vel_finite_and_within_husky_limits(self):
        cmds = [m for kind, m in self.events if kind == 'cmd']
        self.assertGreater(len(cmds), 20, 'too few cmd_vel messages')
        for m in cmds:
            values = (m.linear.x, m.linear.y, m.linear.z, m.angular.x, m.angular.y, m.angular.z)
            self.assertTrue(all(math.isfinite(x) for x in values), str(m))
            self.assertLessEqual(abs(m.linear.x), self.max_v + 1e-9)
            self.assertLessEqual(abs(m.angular.z), self.max_omega + 1e-9)
            self.assertEqual((m.linear.y, m.linear.z, m.angular.x, m.angular.y), (0, 0, 0, 0))

    def test_follows_while_rows_arrive(self):
        names = [m.state_name for m in self.states()]
        self.assertIn('FOLLOWING', names, f'row_state never FOLLOWING: {sorted(set(names))}')
        first_follow = next(i for i, (kind, m) in enumerate(self.events)
                            if kind == 'state' and m.state == RowState.FOLLOWING)
        later_rows = [m for kind, m in self.events[first_follow:] if kind == 'row']
        self.assertTrue(later_rows, 'FOLLOWING only after the last crop_row')
        moving = [m for kind, m in self.events if kind == 'cmd' and m.linear.x > 0]
        self.assertTrue(moving, 'no non-zero cmd_vel while following')

    def test_safe_stop_with_zero_twist_after_the_bag(self):
        stop = self._stopped_after_rows()
        self.assertIsNotNone(stop, 'no SAFE_STOP after the last crop_row: states '
                             f'{[m.state_name for m in self.states()][-5:]}')
        after = self.events[stop + 1:]
        # cmd_vel and row_state are separate topics: skip the twists of the tick of the stop
        # itself and of the one before, whose messages may cross on the way.
        cmds = [m for kind, m in after if kind == 'cmd'][2:]
        self.assertGreaterEqual(len(cmds), 5, 'too few cmd_vel after the stop')
        for m in cmds:
            self.assertEqual((m.linear.x, m.angular.z), (0.0, 0.0))
        states = [m for kind, m in after if kind == 'state']
        self.assertTrue(states)
        self.assertTrue(all(m.state == RowState.SAFE_STOP for m in states),
                        [m.state_name for m in states])
        self.assertTrue(all(math.isfinite(m.time_in_state) and m.time_in_state >= 0
                            for m in states))


if __name__ == '__main__':
    rostest.rosrun('croprow_ros1', 'pipeline_bag', PipelineBagTest, sys.argv)
