#!/usr/bin/env python3
"""rostest check of a field plan in the simulator (sim_field.test): the robot drives ~rows rows,
turning in the headland into the next row (serpentine, first turn left) and re-acquiring it by
vision, and halts after the last row's exit.

Ground truth: the simulator's ``true_offsets`` (x = distance along the rows [m], y = lateral
offset from the nearest row line [m], left of the rows' +x direction, z = heading to the rows
[rad]). y jumps by one spacing when the robot passes midway between two rows; unwrapping it (the
multiple of ~row_spacing that keeps it nearest its last value: the robot moves a few cm per
frame) gives the true lateral position from the start row, so the row under the robot is known
at every frame.

Asserts:
- row_state goes WAITING -> FOLLOWING -> EXITING -> TURNING -> ACQUIRING -> FOLLOWING ... ->
  EXITING -> HALTED with ~rows - 1 turns and no SAFE_STOP, and HALTED says "row N of N: field
  done" (all ~rows rows completed); once HALTED every cmd_vel is zero;
- each new row is the intended one (no wrong-row switch): at the first FOLLOWING frame after
  ACQUIRING, the true row under the robot is row k (k rows to the left of the start row), and the
  robot never changes rows while FOLLOWING or EXITING; it halts on the last row of the plan;
- entry errors at that frame: |lateral| <= ~max_entry_lateral_m and |heading| (to the row
  direction, either way) <= ~max_entry_heading_deg;
- between the row ends (0 <= x <= ~row_length) the robot stays within ~max_lateral_in_rows_m of
  its row line (a Husky wheel touches the neighbouring row at about 0.17 m on 0.5 m rows), and it
  never leaves the headland (body within [-~headland, ~row_length + ~headland] along the rows).

Private parameters: ~rows, ~row_spacing [m], ~row_length [m], ~headland [m], ~half_length [m]
(base_link to the robot's front or back), ~max_entry_lateral_m [m], ~max_entry_heading_deg
[deg], ~max_lateral_in_rows_m [m], ~timeout (wall s).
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


def unwrap(previous, lateral, spacing):
    """The lateral position ``lateral`` + n * ``spacing`` nearest ``previous`` (None: n = 0)."""
    if previous is None:
        return lateral
    return lateral + spacing * round((previous - lateral) / spacing)


def heading_error(z):
    """Angle to the row direction, either way of travel [rad]."""
    a = abs(math.atan2(math.sin(z), math.cos(z)))
    return min(a, math.pi - a)


class SimFieldTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_sim_field')
        cls.rows = int(rospy.get_param('~rows', 3))
        cls.spacing = float(rospy.get_param('~row_spacing', 0.5))
        cls.length = float(rospy.get_param('~row_length', 4.0))
        cls.headland = float(rospy.get_param('~headland', 3.0))
        cls.half_length = float(rospy.get_param('~half_length', 0.5))
        cls.max_entry_lat = float(rospy.get_param('~max_entry_lateral_m', 0.05))
        cls.max_entry_head = math.radians(float(rospy.get_param('~max_entry_heading_deg', 3.0)))
        cls.max_in_rows = float(rospy.get_param('~max_lateral_in_rows_m', 0.10))
        timeout = float(rospy.get_param('~timeout', 300.0))
        cls.lock = threading.Lock()
        cls.states, cls.reasons, cls.after_halt, cls.entries = [], [], [], []
        cls.samples = []          # (state, x along, unwrapped lateral, y, z)
        cls.truth = None          # latest (x, unwrapped lateral, y, z)
        cls.state = None
        cls.halted_at = None

        def on_state(msg):
            with cls.lock:
                if not cls.states or cls.states[-1] != msg.state_name:
                    if (msg.state_name == 'FOLLOWING' and cls.states
                            and cls.states[-1] == 'ACQUIRING'):
                        cls.entries.append(cls.truth)
                    cls.states.append(msg.state_name)
                    cls.reasons.append(msg.reason)
                cls.state = msg.state_name
                if msg.state_name == 'HALTED' and cls.halted_at is None:
                    cls.halted_at = time.monotonic()

        def on_cmd(msg):
            with cls.lock:
                if cls.halted_at is not None:
                    cls.after_halt.append((msg.linear.x, msg.angular.z))

        def on_offsets(msg):
            with cls.lock:
                v = msg.vector
                prev = None if cls.truth is None else cls.truth[1]
                lat = unwrap(prev, v.y, cls.spacing)
                cls.truth = (v.x, lat, v.y, v.z)
                cls.samples.append((cls.state, v.x, lat, v.y, v.z))

        rospy.Subscriber('/row_state', RowState, on_state, queue_size=100)
        rospy.Subscriber('/cmd_vel', Twist, on_cmd, queue_size=100)
        rospy.Subscriber('/true_offsets', Vector3Stamped, on_offsets, queue_size=100)
        wait_until(cls.lock, lambda: (cls.halted_at is not None
                                      and time.monotonic() - cls.halted_at > 2.0)
                   or 'SAFE_STOP' in cls.states, timeout, settle=0.5)

    def row_of(self, lateral):
        return round(lateral / self.spacing)

    def test_states_and_rows_completed(self):
        with self.lock:
            states, reasons = list(self.states), list(self.reasons)
        rospy.loginfo('row states: %s', ' -> '.join(states))
        for s, r in zip(states, reasons):
            rospy.loginfo('  %s: %s', s, r)
        self.assertNotIn('SAFE_STOP', states)
        self.assertEqual(states[-1], 'HALTED')
        self.assertIn(f'row {self.rows} of {self.rows}: field done', reasons[-1])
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
            entries, samples = list(self.entries), list(self.samples)
        self.assertEqual(len(entries), self.rows - 1)
        for k, entry in enumerate(entries, start=1):
            self.assertIsNotNone(entry)
            _, lat, y, z = entry
            rospy.loginfo('row %d entry: true lateral %+.3f m from the start row (row %d), '
                          '%+.1f cm from its line, heading %.2f deg', k + 1, lat,
                          self.row_of(lat), 100 * y, math.degrees(heading_error(z)))
            self.assertEqual(self.row_of(lat), k, f'entered row {self.row_of(lat)}, not {k}')
        # the row under the robot never changes while it follows or exits a row
        for state in ('FOLLOWING', 'EXITING'):
            runs, last = [], None
            for s, _, lat, _, _ in samples:
                if s == state:
                    if last != state:
                        runs.append(set())
                    runs[-1].add(self.row_of(lat))
                last = s
            self.assertEqual([sorted(r) for r in runs],
                             [[k] for k in range(self.rows)], state)
        self.assertEqual(self.row_of(samples[-1][2]), self.rows - 1)

    def test_entry_errors(self):
        with self.lock:
            entries = list(self.entries)
        self.assertEqual(len(entries), self.rows - 1)
        for _, _, y, z in entries:
            self.assertLessEqual(abs(y), self.max_entry_lat)
            self.assertLessEqual(heading_error(z), self.max_entry_head)

    def test_between_the_rows_and_inside_the_headland(self):
        with self.lock:
            samples = list(self.samples)
        self.assertGreater(len(samples), 100)
        inside = [abs(y) for _, x, _, y, _ in samples if 0.0 <= x <= self.length]
        self.assertTrue(inside)
        rospy.loginfo('largest |lateral| between the row ends: %.1f cm', 100 * max(inside))
        self.assertLess(max(inside), self.max_in_rows)
        along = [x for _, x, _, _, _ in samples]
        rospy.loginfo('along the rows: %.2f .. %.2f m (rows 0 .. %g m, headland %g m)',
                      min(along), max(along), self.length, self.headland)
        self.assertGreater(min(along) - self.half_length, -self.headland)
        self.assertLess(max(along) + self.half_length, self.length + self.headland)


if __name__ == '__main__':
    rostest.rosrun('croprow_ros1', 'check_sim_field', SimFieldTest, sys.argv)
