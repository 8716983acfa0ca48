#!/usr/bin/env python3
"""rostest helper node: write the fixture images into a ROS 1 bag, then `rosbag play --clock` it.

The bag is generated at test time into a temporary directory with the `rosbags` library (no
binary bag is committed): one sensor_msgs/Image (bgr8) per image of --images, in name order,
stamped start + lead_in + i * period (header stamp == bag time), optionally a
sensor_msgs/CameraInfo with the same stamp before each image (--camera-info TOPIC: a D435i-like
pinhole scaled to the image size), plus one std_msgs/String at `start` so that /clock runs for
`lead_in` seconds before the first image (stock test nodes such as publishtest wait for /clock
before they subscribe) and one `tail` seconds after the last image, so that /clock keeps running
while the pipeline's watchdog sees its input go stale (and hztest measures in sim time).

rostest runs every <test> in a fresh launch of all the nodes, one test at a time, so the node
must start the playback for whichever test node is running. It latches /clock at the bag's start
time at once (stock test nodes such as publishtest wait for /clock before they subscribe), waits
until the named nodes subscribe to their topics (--wait-node TOPIC=NODE: the detector is up) and
the --wait topics have N subscribers (the test node is up), then plays the bag with /clock.

    play_fixture_bag.py --images DIR --topic /camera/color/image_raw \
        --wait-node /camera/color/image_raw=/row_detector --wait /crop_row=1
    play_fixture_bag.py --images DIR --write-only out.bag      # just write the bag

``--frames N`` writes N frames cycling through the images (a longer sequence from few fixtures);
``--play-rate R`` replays at R x real time (rosbag play -r: sim time runs slower than the wall
clock, so a loaded test machine's processing latency shrinks in sim time).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

START_NS = 1_700_000_000 * 10**9  # bag start time [ns since epoch]


def fixture_images(image_dir: str) -> list[Path]:
    """Image files of a directory in natural name order (2.jpg before 10.jpg)."""
    def key(p: Path):
        return [int(t) if t.isdigit() else t for t in re.split(r'(\d+)', p.name)]

    files = [p for p in Path(image_dir).iterdir()
             if p.suffix.lower() in ('.jpg', '.jpeg', '.png')]
    return sorted(files, key=key)


def image_stamps_ns(count: int, period: float, lead_in: float, start_ns: int = START_NS) -> list[int]:
    return [start_ns + round((lead_in + i * period) * 1e9) for i in range(count)]


def camera_matrix(width: int, height: int) -> list[float]:
    """Row-major K of the nominal RealSense D435i colour camera (croprow_ros1's one definition:
    fx = fy = 610 px at 640 px width, scaled; principal point at the image centre)."""
    from croprow_ros1.control.params import d435i_k

    return d435i_k(width, height)


def write_bag(image_dir: str, bag_path: str, topic: str, period: float = 0.2,
              lead_in: float = 2.0, frame_id: str = 'camera_color_optical_frame',
              camera_info: str | None = None, tail: float = 0.0,
              compressed: str | None = None, frames: int = 0, pattern: str = '') -> list[int]:
    """Write the bag; return the image stamps [ns]. ``compressed`` 'jpeg' or 'png': the images
    as sensor_msgs/CompressedImage (what a RealSense driver's .../image_raw/compressed carries).
    ``frames`` > 0: that many frames cycling through the images; ``pattern``: only this name."""
    import cv2
    import numpy as np
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    Image = ts.types['sensor_msgs/msg/Image']
    Header = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    String = ts.types['std_msgs/msg/String']
    CameraInfo = ts.types['sensor_msgs/msg/CameraInfo']
    Roi = ts.types['sensor_msgs/msg/RegionOfInterest']
    Compressed = ts.types['sensor_msgs/msg/CompressedImage']
    files = [f for f in fixture_images(image_dir) if not pattern or f.name == pattern]
    if not files:
        raise SystemExit(f'no images in {image_dir}' + (f' named {pattern}' if pattern else ''))
    if frames > 0:
        files = [files[i % len(files)] for i in range(frames)]
    stamps = image_stamps_ns(len(files), period, lead_in)
    decoded = {}
    with Writer(bag_path) as writer:
        start = writer.add_connection('/croprow_test/bag_start', String.__msgtype__, typestore=ts)
        writer.write(start, START_NS, ts.serialize_ros1(String(data='start'), String.__msgtype__))
        info_conn = (writer.add_connection(camera_info, CameraInfo.__msgtype__, typestore=ts)
                     if camera_info else None)
        img_type = Compressed.__msgtype__ if compressed else Image.__msgtype__
        conn = writer.add_connection(topic, img_type, typestore=ts)
        for seq, (path, t_ns) in enumerate(zip(files, stamps)):
            bgr = decoded.get(path)
            if bgr is None:
                bgr = decoded[path] = cv2.imread(str(path), cv2.IMREAD_COLOR)
            if bgr is None:
                raise SystemExit(f'cannot read {path}')
            h, w = bgr.shape[:2]
            header = Header(seq=seq, stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9),
                            frame_id=frame_id)
            if info_conn is not None:
                k = camera_matrix(w, h)
                p = [k[0], 0.0, k[2], 0.0, 0.0, k[4], k[5], 0.0, 0.0, 0.0, 1.0, 0.0]
                info = CameraInfo(
                    header=header, height=h, width=w, distortion_model='plumb_bob',
                    D=np.zeros(5), K=np.array(k), R=np.eye(3).reshape(-1), P=np.array(p),
                    binning_x=0, binning_y=0,
                    roi=Roi(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))
                writer.write(info_conn, t_ns, ts.serialize_ros1(info, CameraInfo.__msgtype__))
            if compressed:
                ok, enc = cv2.imencode('.jpg' if compressed == 'jpeg' else '.png', bgr)
                if not ok:
                    raise SystemExit(f'cannot encode {path} as {compressed}')
                msg = Compressed(header=header, format=compressed, data=enc.reshape(-1))
            else:
                msg = Image(header=header, height=h, width=w, encoding='bgr8', is_bigendian=0,
                            step=w * 3, data=bgr.reshape(-1))
            writer.write(conn, t_ns, ts.serialize_ros1(msg, img_type))
        if tail > 0:
            end_ns = stamps[-1] + round(tail * 1e9)
            writer.write(start, end_ns, ts.serialize_ros1(String(data='end'), String.__msgtype__))
    return stamps


def wait_for_subscribers(wanted: dict[str, int], nodes: dict[str, str], timeout: float) -> None:
    """Block until each topic of `wanted` has N subscribers and each node of `nodes` subscribes."""
    import rosgraph

    master = rosgraph.Master('/play_fixture_bag')
    deadline = time.monotonic() + timeout
    while True:
        _, subs, _ = master.getSystemState()
        by_topic = {topic: set(names) for topic, names in subs}
        missing = {t: n for t, n in wanted.items() if len(by_topic.get(t, ())) < n}
        missing.update({t: n for t, n in nodes.items() if n not in by_topic.get(t, ())})
        if not missing:
            return
        if time.monotonic() > deadline:
            raise SystemExit(f'timed out waiting for subscribers: {missing} (have {by_topic})')
        time.sleep(0.1)


def latch_start_clock():
    """Latch /clock at the bag's start time so that sim time is non-zero before playback."""
    import rospy
    from rosgraph_msgs.msg import Clock

    rospy.init_node('play_fixture_bag', disable_signals=True)
    pub = rospy.Publisher('/clock', Clock, queue_size=1, latch=True)
    pub.publish(Clock(clock=rospy.Time(START_NS // 10**9, START_NS % 10**9)))
    return pub


def main(argv=None) -> int:
    argv = [a for a in (sys.argv[1:] if argv is None else argv) if ':=' not in a]  # roslaunch args
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--images', required=True, help='directory of fixture images')
    ap.add_argument('--topic', default='/camera/color/image_raw')
    ap.add_argument('--period', type=float, default=0.2, help='time between images [s]')
    ap.add_argument('--lead-in', type=float, default=2.0, help='clock time before the first image [s]')
    ap.add_argument('--tail', type=float, default=0.0, help='clock time after the last image [s]')
    ap.add_argument('--camera-info', metavar='TOPIC', help='also write a CameraInfo per image')
    ap.add_argument('--compressed', choices=('none', 'jpeg', 'png'), default='none',
                    help='jpeg/png: write sensor_msgs/CompressedImage instead of Image')
    ap.add_argument('--wait', action='append', default=[], metavar='TOPIC=N',
                    help='wait until TOPIC has N subscribers before playing (repeatable)')
    ap.add_argument('--wait-node', action='append', default=[], metavar='TOPIC=NODE',
                    help='wait until NODE subscribes to TOPIC before playing (repeatable)')
    ap.add_argument('--wait-timeout', type=float, default=60.0, help='[s]')
    ap.add_argument('--delay', type=float, default=1.0, help='rosbag play -d: after advertising [s]')
    ap.add_argument('--write-only', metavar='BAG', help='write the bag to BAG and exit')
    ap.add_argument('--frames', type=int, default=0,
                    help='write this many frames, cycling through the images (0: each once)')
    ap.add_argument('--only', default='', metavar='NAME', help='use only the image of this name')
    ap.add_argument('--play-rate', type=float, default=1.0, help='rosbag play -r [x real time]')
    args = ap.parse_args(argv)

    if args.write_only:
        write_bag(args.images, args.write_only, args.topic, args.period, args.lead_in,
                  camera_info=args.camera_info, tail=args.tail,
                  compressed=None if args.compressed == 'none' else args.compressed,
                  frames=args.frames, pattern=args.only)
        return 0
    wanted = {t: int(n) for t, _, n in (w.rpartition('=') for w in args.wait)}
    nodes = {t: n for t, _, n in (w.rpartition('=') for w in args.wait_node)}
    tmp = tempfile.mkdtemp(prefix='croprow_bag_')
    try:
        bag = os.path.join(tmp, 'fixtures.bag')
        write_bag(args.images, bag, args.topic, args.period, args.lead_in,
                  camera_info=args.camera_info, tail=args.tail,
                  compressed=None if args.compressed == 'none' else args.compressed,
                  frames=args.frames, pattern=args.only)
        clock = latch_start_clock()
        wait_for_subscribers(wanted, nodes, args.wait_timeout)
        clock.unregister()  # rosbag play publishes /clock from here on, starting at START_NS
        cmd = ['rosbag', 'play', '--clock', '-d', str(args.delay), '-r', str(args.play_rate),
               '--quiet', bag]
        print('play_fixture_bag:', ' '.join(cmd), flush=True)
        player = subprocess.Popen(cmd)
        try:
            rc = player.wait()
        except KeyboardInterrupt:  # roslaunch shuts the test down before the bag's end
            player.terminate()
            try:
                player.wait(timeout=5)
            except subprocess.TimeoutExpired:
                player.kill()
            rc = 0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return rc


if __name__ == '__main__':
    try:
        sys.exit(main())
    except KeyboardInterrupt:  # roslaunch ends the test while the player still waits
        sys.exit(1)
