#!/usr/bin/env python3
"""rostest check of the simulated closed loop (sim.launch): the robot follows the row to its end,
exits and halts, with the final offsets from the row line within the targets.

Asserts: row_state goes through FOLLOWING and EXITING to HALTED; once HALTED every cmd_vel is
zero; the simulator's true offsets (true_offsets: lateral y [m], heading z [rad]) after the halt
are within ~max_lateral_m and ~max_heading_deg, and the robot is past the row's end.

Private parameters: ~max_lateral_m [m], ~max_heading_deg [deg], ~timeout (wall seconds).
"""

import math
import sys
import threading
import time
import unittest

import rospy
import rostest
from croprow_ros1.msg import RowState
from geometry_msgs.msg import Twist, Vector3Stamped
from wall_wait import wait_until


class SimClosedLoopTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_sim_closed_loop')
        cls.max_lat = float(rospy.get_param('~max_lateral_m', 0.03))
        cls.max_head = float(rospy.get_param('~max_heading_deg', 1.5))
        timeout = float(rospy.get_param('~timeout', 120.0))
        cls.lock = threading.Lock()
        cls.states, cls.after_halt, cls.offsets = [], [], []
        cls.halted_at = None

        def on_state(msg):
            with cls.lock:
                if not cls.states or cls.states[-1] != msg.state_name:
                    cls.states.append(msg.state_name)
                if msg.state_name == 'HALTED' and cls.halted_at is None:
                    cls.halted_at = time.monotonic()

        def on_cmd(msg):
            with cls.lock:
                if cls.halted_at is not None:
                    cls.after_halt.append((msg.linear.x, msg.angular.z))

        def on_offsets(msg):
            with cls.lock:
                cls.offsets.append((msg.vector.x, msg.vector.y, msg.vector.z))

        rospy.Subscriber('/row_state', RowState, on_state, queue_size=50)
        rospy.Subscriber('/cmd_vel', Twist, on_cmd, queue_size=50)
        rospy.Subscriber('/true_offsets', Vector3Stamped, on_offsets, queue_size=50)
        wait_until(cls.lock, lambda: cls.halted_at is not None
                   and time.monotonic() - cls.halted_at > 2.0, timeout, settle=0.5)

    def test_states(self):
        with self.lock:
            states = list(self.states)
        rospy.loginfo('row states: %s', ' -> '.join(states))
        for s in ('FOLLOWING', 'EXITING', 'HALTED'):
            self.assertIn(s, states)
        self.assertLess(states.index('FOLLOWING'), states.index('EXITING'))
        self.assertLess(states.index('EXITING'), states.index('HALTED'))
        self.assertNotIn('SAFE_STOP', states)

    def test_zero_after_halt(self):
        with self.lock:
            cmds = list(self.after_halt)
        self.assertGreater(len(cmds), 5)
        self.assertTrue(all(v == 0.0 and w == 0.0 for v, w in cmds))

    def test_final_offsets(self):
        with self.lock:
            final = self.offsets[-1] if self.offsets else None
        self.assertIsNotNone(final)
        s, lat, head = final
        rospy.loginfo('final: %.2f m along, lateral %+.2f cm, heading %+.2f deg', s, 100 * lat,
                      math.degrees(head))
        self.assertGreater(s, 5.0)  # past the row end (5 m)
        self.assertLess(abs(lat), self.max_lat)
        self.assertLess(abs(math.degrees(head)), self.max_head)


if __name__ == '__main__':
    rostest.rosrun('croprow_ros1', 'check_sim_closed_loop', SimClosedLoopTest, sys.argv)
