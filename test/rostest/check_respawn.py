#!/usr/bin/env python3
"""rostest check: a node killed with SIGKILL is respawned by roslaunch and the pipeline recovers.

With the pipeline FOLLOWING on the replayed bag, kill -9 row_state_machine: cmd_vel stops (the
Husky's 0.25 s command timeout is then the last line of defence), the respawned node starts in
WAITING with zero twists (never the old command) and follows again. Then kill -9 segmentation:
the rows stop, the state machine gives zero twist within ~max_stop_s of the last image's stamp,
and after the respawn the robot follows again. Prints the measured times (sim time).
"""

import os
import signal
import sys
import threading
import time
import unittest
import xmlrpc.client

import rosgraph
import rospy
import rostest
from croprow_ros1.msg import CropRow, RowState
from geometry_msgs.msg import Twist


def node_pid(name: str) -> int:
    master = rosgraph.Master('/check_respawn')
    uri = master.lookupNode(name)
    code, _, pid = xmlrpc.client.ServerProxy(uri).getPid('/check_respawn')
    if code != 1:
        raise RuntimeError(f'getPid of {name} failed')
    return int(pid)


class RespawnTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_respawn')
        cls.max_stop = float(rospy.get_param('~max_stop_s', 0.35))
        cls.respawn_delay = float(rospy.get_param('~respawn_delay', 1.0))  # [s] as launched
        cls.recover_s = float(rospy.get_param('~recover_wall_s', 30.0))
        cls.lock = threading.Lock()
        cls.cmds, cls.states, cls.rows = [], [], []
        rospy.Subscriber('/cmd_vel', Twist, cls._on_cmd, queue_size=1000)
        rospy.Subscriber('/row_state', RowState, cls._on_state, queue_size=1000)
        rospy.Subscriber('/crop_row', CropRow, cls._on_row, queue_size=1000)
        cls.result = {}
        cls.run_scenario()

    @classmethod
    def _on_cmd(cls, msg):
        with cls.lock:
            cls.cmds.append((rospy.get_time(), time.monotonic(), msg.linear.x, msg.angular.z))

    @classmethod
    def _on_state(cls, msg):
        with cls.lock:
            cls.states.append((msg.header.stamp.to_sec(), time.monotonic(), msg.state_name))

    @classmethod
    def _on_row(cls, msg):
        with cls.lock:
            cls.rows.append((msg.header.stamp.to_sec(), time.monotonic()))

    @classmethod
    def wait_for(cls, pred, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not rospy.is_shutdown():
            with cls.lock:
                if pred():
                    return True
            time.sleep(0.05)
        return False

    @classmethod
    def following_since(cls, wall, after_stop=False):
        """True once row_state is FOLLOWING with a moving twist after the wall time ``wall``
        (with ``after_stop``: after a SAFE_STOP that came after ``wall``)."""
        if after_stop:
            stops = [w for _, w, s in cls.states if w > wall and s == 'SAFE_STOP']
            if not stops:
                return False
            wall = stops[0]
        return (any(w > wall and s == 'FOLLOWING' for _, w, s in cls.states)
                and any(w > wall and v > 0 for _, w, v, _ in cls.cmds))

    @classmethod
    def run_scenario(cls):
        r = cls.result
        r['following'] = cls.wait_for(lambda: cls.following_since(0.0), 120.0)
        if not r['following']:
            return
        time.sleep(1.0)
        # 1. the state machine dies
        pid = node_pid('/row_state_machine')
        with cls.lock:
            r['sm_kill_wall'] = time.monotonic()
            r['sm_kill_sim'] = rospy.get_time()
        os.kill(pid, signal.SIGKILL)
        r['sm_back'] = cls.wait_for(lambda: cls.following_since(r['sm_kill_wall']), cls.recover_s)
        with cls.lock:
            # a twist the killed process published just before SIGKILL can still arrive a few ms
            # after it: the respawned process starts only ~respawn_delay later, so arrivals
            # within half of it are the old process's, not the new one's first command
            after = [c for c in cls.cmds if c[1] > r['sm_kill_wall'] + 0.5 * cls.respawn_delay]
            r['sm_after'] = after[:]
            r['sm_pid2'] = None
        try:
            r['sm_pid2'] = node_pid('/row_state_machine')
        except Exception:
            pass
        r['sm_pid'] = pid
        time.sleep(1.0)
        # 2. the segmentation dies: no rows
        pid = node_pid('/segmentation')
        with cls.lock:
            r['seg_kill_wall'] = time.monotonic()
        os.kill(pid, signal.SIGKILL)
        r['seg_back'] = cls.wait_for(lambda: cls.following_since(r['seg_kill_wall'], True),
                                     cls.recover_s)
        r['seg_pid'] = pid
        try:
            r['seg_pid2'] = node_pid('/segmentation')
        except Exception:
            r['seg_pid2'] = None
        with cls.lock:
            r['cmds'], r['states'], r['rows'] = list(cls.cmds), list(cls.states), list(cls.rows)

    def test_1_state_machine_respawns_and_follows_again(self):
        r = self.result
        self.assertTrue(r['following'], 'never FOLLOWING before the kill')
        self.assertTrue(r['sm_back'], 'not FOLLOWING again after the state machine was killed')
        self.assertNotEqual(r['sm_pid'], r['sm_pid2'], 'no new process')
        after = r['sm_after']
        # the first command of the respawned node is zero: it starts WAITING, never resumes blind
        self.assertTrue(after)
        self.assertEqual((after[0][2], after[0][3]), (0.0, 0.0), after[:3])
        gap = after[0][1] - r['sm_kill_wall']
        first_move = next(w for _, w, v, _ in after if v > 0)
        print(f'RESPAWN row_state_machine: no cmd_vel for {gap:.2f} s wall (the Husky stops '
              f'after 0.25 s), moving again {first_move - r["sm_kill_wall"]:.2f} s wall after '
              'the kill', flush=True)

    def test_2_segmentation_respawns_rows_come_back(self):
        r = self.result
        self.assertTrue(r.get('seg_back'), 'not FOLLOWING again after segmentation was killed')
        self.assertNotEqual(r['seg_pid'], r['seg_pid2'])
        kill = r['seg_kill_wall']
        before = [(s, w) for s, w in r['rows'] if w <= kill]
        last_stamp = max(s for s, _ in before)
        zero = None
        for sim, wall, v, w in r['cmds']:
            if wall > kill and v == 0.0 and w == 0.0:
                zero = sim
                break
        self.assertIsNotNone(zero)
        print(f'RESPAWN segmentation: zero twist {zero - last_stamp:.3f} s (sim) after the last '
              'image\'s stamp', flush=True)
        self.assertLessEqual(zero - last_stamp, self.max_stop)
        stop = next(w for _, w, s in r['states'] if w > kill and s == 'SAFE_STOP')
        back = next(w for _, w, s in r['states'] if w > stop and s == 'FOLLOWING')
        print(f'RESPAWN segmentation: FOLLOWING again {back - kill:.2f} s wall after the kill',
              flush=True)


if __name__ == '__main__':
    rostest.rosrun('croprow_ros1', 'respawn', RespawnTest, sys.argv)
