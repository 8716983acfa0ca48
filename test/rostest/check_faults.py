#!/usr/bin/env python3
"""rostest check of the pipeline's safety under faults injected into a replayed bag.

fault_injector.py announces each phase on ``fault_phase``; this node records cmd_vel (with the
sim time of its arrival), row_state and crop_row, and checks per phase:

- good: FOLLOWING most of the phase's second half and moving at its end (recovery after each
  fault)
- stop (images stop): zero twist within ~max_stop_s of the last image's stamp, zero until the
  images come back
- malformed, stale: zero twist within ~max_stop_s of the last good image's stamp, zero through
  the fault; FOLLOWING again in the next good phase
- intermittent (one good frame in 3): zero within ~max_intermittent_s, zero to the phase's end
- false_eor: EXITING during the phase, back to FOLLOWING ("false end of row") once the full rows
  return, never HALTED

Times are sim time (bag replay at ~play_rate real time, /use_sim_time). Each measured time to
zero twist is printed as ``FAULT <name>: zero twist <t> s after the last good image``.
"""

import math
import sys
import threading
import unittest

import rospy
import rostest
from croprow_ros1.msg import CropRow, RowState
from geometry_msgs.msg import Twist
from std_msgs.msg import String
from wall_wait import wait_until


class FaultTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_faults')
        get = rospy.get_param
        cls.max_stop = float(get('~max_stop_s', 0.35))
        cls.max_intermittent = float(get('~max_intermittent_s', 1.0))
        cls.recover_within = float(get('~recover_within_s', 2.0))
        cls.lock = threading.Lock()
        cls.phases = []   # (name, start, last good frame stamp before it)
        cls.cmds = []     # (sim time, v, omega)
        cls.states = []   # (stamp, name, reason)
        cls.rows = []     # (stamp, valid)
        rospy.Subscriber('fault_phase', String, cls._on_phase, queue_size=100)
        rospy.Subscriber('/cmd_vel', Twist, cls._on_cmd, queue_size=1000)
        rospy.Subscriber('/row_state', RowState, cls._on_state, queue_size=1000)
        rospy.Subscriber('/crop_row', CropRow, cls._on_row, queue_size=1000)
        wait_until(cls.lock, lambda: cls.phases and cls.phases[-1][0] == 'end',
                   float(get('~timeout', 240.0)))
        with cls.lock:
            cls.phases, cls.cmds = list(cls.phases), list(cls.cmds)
            cls.states, cls.rows = list(cls.states), list(cls.rows)
        cls.report = {}
        cls.report_path = get('~report', '')

    @classmethod
    def tearDownClass(cls):
        if cls.report_path:
            import json

            with open(cls.report_path, 'w') as f:
                json.dump(cls.report, f, indent=1, sort_keys=True)

    @classmethod
    def _on_phase(cls, msg):
        name, start, last = msg.data.split()
        with cls.lock:
            cls.phases.append((name, float(start), float(last)))

    @classmethod
    def _on_cmd(cls, msg):
        with cls.lock:
            cls.cmds.append((rospy.get_time(), msg.linear.x, msg.angular.z))

    @classmethod
    def _on_state(cls, msg):
        with cls.lock:
            cls.states.append((msg.header.stamp.to_sec(), msg.state_name, msg.reason))

    @classmethod
    def _on_row(cls, msg):
        with cls.lock:
            cls.rows.append((msg.header.stamp.to_sec(), msg.valid))

    # -- helpers ---------------------------------------------------------------------------

    def spans(self, name):
        """(start, end, last good frame stamp before the start) of every phase ``name``."""
        self.assertTrue(self.phases and self.phases[-1][0] == 'end',
                        f'the fault schedule did not finish: {self.phases}')
        out = []
        for (n, start, last), (_, end, _) in zip(self.phases, self.phases[1:]):
            if n == name:
                out.append((start, end, last))
        self.assertTrue(out, f'no {name} phase in {self.phases}')
        return out

    def cmds_between(self, t0, t1):
        return [c for c in self.cmds if t0 <= c[0] < t1]

    def states_between(self, t0, t1):
        return [s for s in self.states if t0 <= s[0] < t1]

    def first_zero_after(self, t0, t1):
        """Sim time of the first zero cmd_vel in [t0, t1) after which every cmd_vel up to t1 is
        zero, or None."""
        cmds = self.cmds_between(t0, t1)
        zero_from = None
        for t, v, w in cmds:
            if v == 0.0 and w == 0.0:
                zero_from = t if zero_from is None else zero_from
            else:
                zero_from = None
        return zero_from

    def moving_in(self, t0, t1):
        return any(v > 0.0 for _, v, _ in self.cmds_between(t0, t1))

    def check_stops(self, name, limit):
        times = []
        for start, end, last in self.spans(name):
            self.assertTrue(self.moving_in(start - 1.0, start),
                            f'{name}: not moving before the fault at {start:.2f}')
            zero = self.first_zero_after(last, end)
            self.assertIsNotNone(zero, f'{name} at {start:.2f}: cmd_vel not zero through the '
                                 f'fault: {self.cmds_between(last, end)[-5:]}')
            times.append(zero - last)
            self.report.setdefault(name, {})['zero_after_last_good_s'] = round(zero - last, 4)
            print(f'FAULT {name}: zero twist {zero - last:.3f} s after the last good image '
                  f'(stamp {last:.3f}), {zero - start:.3f} s after the fault began', flush=True)
            self.assertLessEqual(zero - last, limit,
                                 f'{name}: zero twist only {zero - last:.3f} s after the last '
                                 'good image')
        return times

    def check_recovers_after(self, name):
        for _, end, _ in self.spans(name):
            nxt = next((p for p in self.phases if p[1] >= end - 1e-6), None)
            self.assertIsNotNone(nxt)
            stop = end + self.recover_within
            states = self.states_between(end, stop)
            follow = [t for t, s, _ in states if s == 'FOLLOWING']
            self.assertTrue(follow, f'{name}: no FOLLOWING within {self.recover_within} s after '
                            f'the fault ended: {sorted({s for _, s, _ in states})}')
            self.assertTrue(self.moving_in(follow[0], stop), f'{name}: not moving after recovery')
            print(f'FAULT {name}: FOLLOWING again {follow[0] - end:.3f} s after good images '
                  'returned', flush=True)
            self.report.setdefault(name, {})['following_again_s'] = round(follow[0] - end, 4)

    # -- tests -----------------------------------------------------------------------------

    def test_good_phases_follow(self):
        """Each good phase ends FOLLOWING most of its second half (a loaded machine may miss a
        frame deadline now and then: the robot then stops, as it must) and moving."""
        for start, end, _ in self.spans('good'):
            half = self.states_between((start + end) / 2, end)
            share = sum(s == 'FOLLOWING' for _, s, _ in half) / max(1, len(half))
            self.assertGreaterEqual(share, 0.5, f'good phase {start:.2f}-{end:.2f}: FOLLOWING '
                                    f'{share:.2f} of its second half, last {half[-3:]}')
            self.assertTrue(self.moving_in(end - 1.0, end))

    def test_images_stop(self):
        self.check_stops('stop', self.max_stop)
        self.check_recovers_after('stop')

    def test_malformed_frames(self):
        self.check_stops('malformed', self.max_stop)
        self.check_recovers_after('malformed')

    def test_stale_stamps(self):
        self.check_stops('stale', self.max_stop)
        self.check_recovers_after('stale')

    def test_intermittent_rows(self):
        self.check_stops('intermittent', self.max_intermittent)
        for start, end, _ in self.spans('intermittent'):
            valid = [ok for t, ok in self.rows if start <= t < end]
            self.assertTrue(any(valid), 'intermittent: no good row came through at all')
        self.check_recovers_after('intermittent')

    def test_false_end_of_row_aborts(self):
        for start, end, _ in self.spans('false_eor'):
            states = self.states_between(start, end + self.recover_within)
            names = [s for _, s, _ in states]
            self.assertIn('EXITING', names, f'false_eor: never EXITING: {sorted(set(names))}')
            i = names.index('EXITING')
            after = states[i:]
            back = [(t, r) for t, s, r in after if s == 'FOLLOWING']
            self.assertTrue(back, f'false_eor: not back to FOLLOWING: {sorted(set(names))}')
            self.assertIn('false end of row', back[0][1])
            self.assertNotIn('HALTED', names)
            self.report['false_eor'] = {'exiting_after_s': round(states[i][0] - start, 4),
                                        'following_again_s': round(back[0][0] - end, 4)}
            print(f'FAULT false_eor: EXITING at {states[i][0] - start:.3f} s, FOLLOWING again '
                  f'{back[0][0] - end:.3f} s after the full rows returned', flush=True)

    def test_cmd_vel_finite_and_bounded(self):
        self.assertGreater(len(self.cmds), 100)
        for _, v, w in self.cmds:
            self.assertTrue(math.isfinite(v) and math.isfinite(w))
            self.assertLessEqual(abs(v), 1.0)
            self.assertLessEqual(abs(w), 2.0)


if __name__ == '__main__':
    rostest.rosrun('croprow_ros1', 'fault_injection', FaultTest, sys.argv)
