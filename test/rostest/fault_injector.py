#!/usr/bin/env python3
"""rostest helper node: relay the replayed bag's images into the pipeline with scheduled faults.

Subscribes ``~input`` (sensor_msgs/Image, the bag), publishes ``~output`` (the camera topic the
pipeline reads). ``~phases`` is a list of [name, duration s]; phase k covers the image stamps
[t0 + sum of the earlier durations, + its duration) with t0 the first image's stamp. Faults:

- ``good``: pass the frame through
- ``stop``: drop it (the camera stops)
- ``malformed``: a frame whose header does not match its data (alternately data cut to half,
  and bgr8 data announced as mono8, i.e. data longer than step * height)
- ``stale``: the frame with its stamp ``~stale_by`` s older (a slow driver / pipeline)
- ``intermittent``: one frame in ``~intermittent_every`` passes, the others are black (no row)
- ``false_eor``: the top of the frame blacked out, from ``~eor_blank_start`` of the height
  growing to ``~eor_blank`` over ``~eor_ramp_frames`` frames, then held: the rows seem to end
  (the end comes down the image as at a real row's end), while the next phase's frames show
  them continuing (a gap in the crop, a false end of row)

Each phase start is announced on ``fault_phase`` (std_msgs/String "NAME START_STAMP_S
LAST_FRAME_BEFORE_S"), the last with "end END_S LAST_S"; stamps are the bag's (sim) time.
"""

from __future__ import annotations

import threading

import numpy as np
import rospy
from sensor_msgs.msg import Image
from std_msgs.msg import String


class FaultInjector:
    def __init__(self):
        self.phases = [(str(n), float(d)) for n, d in rospy.get_param('~phases')]
        self.stale_by = float(rospy.get_param('~stale_by', 0.6))
        self.every = int(rospy.get_param('~intermittent_every', 3))
        self.blank = float(rospy.get_param('~eor_blank', 0.58))
        self.blank_start = float(rospy.get_param('~eor_blank_start', 0.2))
        self.ramp = int(rospy.get_param('~eor_ramp_frames', 15))
        self.pub = rospy.Publisher('~output', Image, queue_size=10)
        self.phase_pub = rospy.Publisher('fault_phase', String, queue_size=50)
        self.lock = threading.Lock()
        self.t0 = None
        self.current = -1
        self.in_phase = 0
        self.last_out = float('nan')
        self.sub = rospy.Subscriber('~input', Image, self.on_image, queue_size=50,
                                    buff_size=2 ** 26)
        self.end_timer = None

    def phase_of(self, stamp: float) -> int:
        t = stamp - self.t0
        for i, (_, d) in enumerate(self.phases):
            if t < d - 1e-6:
                return i
            t -= d
        return len(self.phases)

    def announce(self, index: int):
        start = self.t0 + sum(d for _, d in self.phases[:index])
        name = self.phases[index][0] if index < len(self.phases) else 'end'
        self.phase_pub.publish(String(data=f'{name} {start:.6f} {self.last_out:.6f}'))
        rospy.loginfo('fault_injector: phase %s from %.3f', name, start)

    def on_image(self, msg: Image):
        with self.lock:
            stamp = msg.header.stamp.to_sec()
            if self.t0 is None:
                self.t0 = stamp
            index = self.phase_of(stamp)
            while self.current < index:
                self.current += 1
                self.in_phase = 0
                self.announce(self.current)
            name = self.phases[index][0] if index < len(self.phases) else 'good'
            k = self.in_phase
            self.in_phase += 1
            out = self.apply(name, msg, k)
            if out is not None:
                self.pub.publish(out)
                if name != 'stale':
                    self.last_out = stamp

    def apply(self, name: str, msg: Image, k: int):
        if name == 'good':
            return msg
        if name == 'stop':
            return None
        if name == 'stale':
            msg.header.stamp = msg.header.stamp - rospy.Duration.from_sec(self.stale_by)
            return msg
        if name == 'malformed':
            if k % 2 == 0:
                msg.data = bytes(msg.data[: len(msg.data) // 2])
            else:
                msg.encoding, msg.step = 'mono8', msg.width
            return msg
        if name == 'intermittent':
            if k % self.every == 0:
                return msg
            msg.data = bytes(len(msg.data))
            return msg
        if name == 'false_eor':
            rows = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.step).copy()
            a = min(1.0, k / max(1, self.ramp - 1))
            frac = self.blank_start + (self.blank - self.blank_start) * a
            rows[: round(frac * msg.height)] = 0
            msg.data = rows.tobytes()
            return msg
        raise ValueError(f'unknown fault {name!r}')


def main():
    rospy.init_node('fault_injector')
    inj = FaultInjector()
    total = sum(d for _, d in inj.phases)

    def watch(_event):  # announce the end once sim time passes the schedule
        with inj.lock:
            if inj.t0 is not None and inj.current < len(inj.phases) \
                    and rospy.get_time() > inj.t0 + total:
                inj.current = len(inj.phases)
                inj.announce(inj.current)

    rospy.Timer(rospy.Duration(0.1), watch)
    rospy.spin()


if __name__ == '__main__':
    main()
