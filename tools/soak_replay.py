#!/usr/bin/env python3
"""Soak benchmark (not in CI): the launched pipeline fed a replayed bag for a long time.

Starts launch/croprow_pipeline.launch on a private master (as ``croprow bench --ros``), replays
the camera frames of a bag (default: one written from the field frames in test/fixtures) in a
loop at ``--rate`` Hz, restamped with the wall clock, for ``--minutes``, and reports:

* RSS of every node sampled every ``--sample`` s: the value after the warm-up minute, at the end,
  the growth and its slope (least squares, MB per hour);
* dropped output periods: gaps between consecutive ``cmd_vel`` messages longer than 1.5 periods
  of the state machine's rate, and longer than 0.25 s (the Husky would have stopped);
* frames published / CropRows received, SAFE_STOP episodes and the time spent FOLLOWING.

    source tools/env.sh
    tools/soak_replay.py --minutes 30 --rate 15 --json soak.json      # the full soak
    tools/soak_replay.py --minutes 3                                   # a short check
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--minutes', type=float, default=30.0)
    ap.add_argument('--rate', type=float, default=15.0, help='camera rate [Hz]')
    ap.add_argument('--size', default='640x480', help='frame size of the default bag')
    ap.add_argument('--bag', help='replay the camera frames of this bag instead')
    ap.add_argument('--threads', type=int, default=1, help='segmentation threads')
    ap.add_argument('--sample', type=float, default=10.0, help='RSS sampling period [s]')
    ap.add_argument('--json', help='write the figures here')
    a = ap.parse_args(argv)

    from croprow_ros1.nodes import bench_ros as br

    tmp = Path(tempfile.mkdtemp(prefix='croprow_soak_'))
    bag = a.bag
    if bag is None:
        bag = str(tmp / 'field.bag')
        br.write_bag(bag, br.field_frames(br.parse_size(a.size)), rate=a.rate, compressed=False)
    images, info, _ = br.read_bag(bag)
    if info is None:
        from sensor_msgs.msg import CameraInfo

        info = CameraInfo(width=images[0].width, height=images[0].height,
                          K=br.camera_k(images[0].width, images[0].height))
    port = br._free_port()
    env = dict(os.environ, ROS_MASTER_URI=f'http://127.0.0.1:{port}',
               ROS_HOME=str(tmp / 'ros_home'), ROS_LOG_DIR=str(tmp / 'ros_home' / 'log'))
    cmd = ['roslaunch', '-p', str(port), 'croprow_ros1', 'croprow_pipeline.launch',
           f'image:={br.IMAGE_TOPIC}', f'camera_info:={br.INFO_TOPIC}', f'threads:={a.threads}',
           'output:=log', 'respawn:=false']
    print('soak: ' + ' '.join(cmd), flush=True)
    launch = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                              stderr=open(tmp / 'roslaunch.err', 'w'))
    os.environ.update({k: env[k] for k in ('ROS_MASTER_URI', 'ROS_HOME', 'ROS_LOG_DIR')})
    try:
        res = soak(launch, images, info, a, br)
    finally:
        br.stop(launch)
    print(json.dumps(res, indent=1))
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))
    return 0


def soak(launch, images, info, a, br) -> dict:
    from xmlrpc.client import ServerProxy

    import rosgraph
    import rospy
    from croprow_ros1.msg import CropRow, RowState
    from geometry_msgs.msg import Twist
    from sensor_msgs.msg import CameraInfo, Image

    deadline = time.monotonic() + 90
    while not rosgraph.is_master_online():
        if launch.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError('the pipeline launch did not start a master')
        time.sleep(0.2)
    rospy.init_node('croprow_soak', anonymous=True, disable_signals=True)
    master = rosgraph.Master('/croprow_soak')
    lock = threading.Lock()
    cmd_times, rows, states = [], [0], []

    def on_cmd(_msg):
        with lock:
            cmd_times.append(time.monotonic())

    def on_row(_msg):
        with lock:
            rows[0] += 1

    def on_state(msg):
        with lock:
            if not states or states[-1][1] != msg.state_name:
                states.append((time.monotonic(), msg.state_name))

    rospy.Subscriber('/cmd_vel', Twist, on_cmd, queue_size=1000, tcp_nodelay=True)
    rospy.Subscriber('/crop_row', CropRow, on_row, queue_size=1000)
    rospy.Subscriber('/row_state', RowState, on_state, queue_size=1000)
    pub = rospy.Publisher(br.IMAGE_TOPIC, Image, queue_size=1)
    info_pub = rospy.Publisher(br.INFO_TOPIC, CameraInfo, queue_size=1)
    want = {br.IMAGE_TOPIC: '/segmentation', '/crop_row_mask': '/row_detector',
            '/crop_row': '/controller', '/cmd_vel_follow': '/row_state_machine'}
    while True:
        _, subs, _ = master.getSystemState()
        by = {t: set(n) for t, n in subs}
        if all(node in by.get(t, ()) for t, node in want.items()):
            break
        if launch.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f'the pipeline nodes did not come up (have {by})')
        time.sleep(0.2)
    pids = {n: int(ServerProxy(master.lookupNode('/' + n)).getPid('/croprow_soak')[2])
            for n in br.NODES}
    rate_hz = float(rospy.get_param('/row_state_machine/rate_hz', 30.0))
    time.sleep(1.0)
    period = 1.0 / a.rate
    total = a.minutes * 60.0
    warm = min(60.0, total / 5)
    rss = {n: [] for n in br.NODES}
    t0 = time.monotonic()
    next_t, next_sample, i = t0, t0, 0
    frames = 0
    while True:
        now = time.monotonic()
        if now - t0 >= total:
            break
        if launch.poll() is not None:
            raise RuntimeError('the pipeline launch ended during the soak')
        if now >= next_sample:
            for n, p in pids.items():
                rss[n].append((now - t0, br._proc_mem_mb(p)[0]))
            next_sample += a.sample
        msg = images[i % len(images)]
        stamp = rospy.Time.from_sec(time.time())
        msg.header.stamp = stamp
        msg.header.seq = i
        info.header.stamp = stamp
        info_pub.publish(info)
        pub.publish(msg)
        frames += 1
        i += 1
        next_t += period
        time.sleep(max(0.0, next_t - time.monotonic()))
    t_end = time.monotonic()
    time.sleep(1.0)
    with lock:
        times = np.array([t for t in cmd_times if t0 + warm <= t <= t_end])
        st = list(states)
        n_rows = rows[0]
    gaps = np.diff(times) if times.size > 1 else np.array([])
    out = {'config': {'minutes': a.minutes, 'rate_hz': a.rate, 'size': f'{images[0].width}x'
                      f'{images[0].height}', 'state_machine_rate_hz': rate_hz,
                      'threads': a.threads, 'nproc': os.cpu_count(),
                      'loadavg_1min_end': round(os.getloadavg()[0], 2)},
           'frames_published': frames, 'crop_rows': n_rows,
           'cmd_vel': {'messages': int(times.size),
                       'rate_hz': round(times.size / max(1e-9, t_end - t0 - warm), 2),
                       'gaps_over_1.5_periods': int((gaps > 1.5 / rate_hz).sum()),
                       'gaps_over_0.25_s': int((gaps > 0.25).sum()),
                       'max_gap_s': round(float(gaps.max()), 3) if gaps.size else None}}
    safe = [(t, s) for t, s in st if s == 'SAFE_STOP' and t >= t0 + warm]
    follow_s = 0.0
    for (t, s), nxt in zip(st, [*st[1:], (t_end, '')]):
        if s == 'FOLLOWING':
            follow_s += max(0.0, min(nxt[0], t_end) - max(t, t0 + warm))
    out['safe_stop_episodes'] = len(safe)
    out['following_share'] = round(follow_s / max(1e-9, t_end - t0 - warm), 3)
    out['rss_mb'] = {}
    for n, samples in rss.items():
        s = [(t, m) for t, m in samples if t >= warm]
        if len(s) >= 2:
            ts, ms = np.array(s).T
            slope = float(np.polyfit(ts, ms, 1)[0]) * 3600.0
            out['rss_mb'][n] = {'after_warmup': round(ms[0], 1), 'end': round(ms[-1], 1),
                                'growth': round(ms[-1] - ms[0], 1),
                                'slope_mb_per_h': round(slope, 1)}
    rospy.signal_shutdown('soak done')
    return out


if __name__ == '__main__':
    sys.exit(main())
