#!/usr/bin/env python3
"""rostest check of a field plan in the simulator (sim_field.test): the robot drives ~rows rows,
turning in the headland into the next row (serpentine) and re-acquiring it, and halts after the
last row's exit.

Asserts: row_state goes FOLLOWING -> EXITING -> TURNING -> ACQUIRING -> FOLLOWING ... -> HALTED
with rows - 1 turns, no SAFE_STOP, and HALTED's reason "field done"; once HALTED every cmd_vel is
zero; each new row is the intended one: when FOLLOWING starts again, the wheel odometry's lateral
displacement from the start is (row index) x ~row_spacing within a third of a spacing (a
neighbouring row would be a whole spacing off) and the simulator's true offset from the nearest
row line is below 8 cm; the robot never leaves the headland (true_offsets x within
[-~headland, ~row_length + ~headland]).

Private parameters: ~rows, ~row_spacing [m], ~row_length [m], ~headland [m], ~timeout (wall s).
"""

import sys
import threading
import time
import unittest

import rospy
import rostest
from croprow_ros1.msg import RowState
from geometry_msgs.msg import Twist, Vector3Stamped
from nav_msgs.msg import Odometry
from wall_wait import wait_until


class SimFieldTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_sim_field')
        cls.rows = int(rospy.get_param('~rows', 3))
        cls.spacing = float(rospy.get_param('~row_spacing', 0.5))
        cls.length = float(rospy.get_param('~row_length', 4.0))
        cls.headland = float(rospy.get_param('~headland', 3.0))
        timeout = float(rospy.get_param('~timeout', 300.0))
        cls.lock = threading.Lock()
        cls.states, cls.reasons, cls.after_halt, cls.entries = [], [], [], []
        cls.along = []
        cls.odom_y = None
        cls.offset = None
        cls.halted_at = None

        def on_state(msg):
            with cls.lock:
                if not cls.states or cls.states[-1] != msg.state_name:
                    if (msg.state_name == 'FOLLOWING' and cls.states
                            and cls.states[-1] == 'ACQUIRING'):
                        cls.entries.append((cls.odom_y, cls.offset))
                    cls.states.append(msg.state_name)
                    cls.reasons.append(msg.reason)
                if msg.state_name == 'HALTED' and cls.halted_at is None:
                    cls.halted_at = time.monotonic()

        def on_cmd(msg):
            with cls.lock:
                if cls.halted_at is not None:
                    cls.after_halt.append((msg.linear.x, msg.angular.z))

        def on_offsets(msg):
            with cls.lock:
                cls.offset = msg.vector.y
                cls.along.append(msg.vector.x)

        def on_odom(msg):
            with cls.lock:
                cls.odom_y = msg.pose.pose.position.y

        rospy.Subscriber('/row_state', RowState, on_state, queue_size=50)
        rospy.Subscriber('/cmd_vel', Twist, on_cmd, queue_size=50)
        rospy.Subscriber('/true_offsets', Vector3Stamped, on_offsets, queue_size=50)
        rospy.Subscriber('/odom', Odometry, on_odom, queue_size=50)
        wait_until(cls.lock, lambda: (cls.halted_at is not None
                                      and time.monotonic() - cls.halted_at > 2.0)
                   or 'SAFE_STOP' in cls.states, timeout, settle=0.5)

    def test_states(self):
        with self.lock:
            states, reasons = list(self.states), list(self.reasons)
        rospy.loginfo('row states: %s', ' -> '.join(states))
        for s, r in zip(states, reasons):
            rospy.loginfo('  %s: %s', s, r)
        self.assertNotIn('SAFE_STOP', states)
        self.assertEqual(states[-1], 'HALTED')
        self.assertIn('field done', reasons[-1])
        self.assertEqual(states.count('TURNING'), self.rows - 1)
        cycle = ['FOLLOWING', 'EXITING', 'TURNING', 'ACQUIRING']
        first = states.index('FOLLOWING')
        self.assertEqual(states[first:], cycle * (self.rows - 1) + ['FOLLOWING', 'EXITING',
                                                                     'HALTED'])

    def test_zero_after_halt(self):
        with self.lock:
            cmds = list(self.after_halt)
        self.assertGreater(len(cmds), 5)
        self.assertTrue(all(v == 0.0 and w == 0.0 for v, w in cmds))

    def test_each_new_row_is_the_intended_one(self):
        with self.lock:
            entries = list(self.entries)
        self.assertEqual(len(entries), self.rows - 1)
        for k, (odom_y, offset) in enumerate(entries, start=1):
            rospy.loginfo('row %d entry: odometry y %+.3f m (row at %+.3f), true offset from '
                          'the nearest row %+.1f cm', k + 1, odom_y, k * self.spacing,
                          100 * offset)
            self.assertLess(abs(odom_y - k * self.spacing), self.spacing / 3)
            self.assertLess(abs(offset), 0.08)

    def test_inside_the_headland(self):
        with self.lock:
            along = list(self.along)
        self.assertTrue(along)
        self.assertGreater(min(along), -self.headland)
        self.assertLess(max(along), self.length + self.headland)


if __name__ == '__main__':
    rostest.rosrun('croprow_ros1', 'check_sim_field', SimFieldTest, sys.argv)
