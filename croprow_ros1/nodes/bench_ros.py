"""``croprow bench --ros``: the launched pipeline's latency, frame rates, drops, CPU and RSS.

Starts ``croprow_pipeline.launch`` on a private master (``roslaunch -p PORT``), feeds it the
camera frames of a bag (``--bag``; default: one written from the field frames in
test/fixtures, CRDLD v1 sugar beet and v2 maize, resized to ``--size``) at ``--rate`` Hz,
restamped with the wall clock at publication, and measures in this process:

* image stamp -> ``crop_row`` arrival (the CropRow carries the image header);
* image stamp -> arrival of the ``cmd_vel`` carrying that row: the first ``cmd_vel_follow``
  after the CropRow, then the first ``cmd_vel`` equal to it (the state machine FOLLOWING);
* the rate of every topic, frames in / processed / dropped, and per node CPU % (of one core)
  and RSS from /proc.

``--in-process`` launches it with ``segmentation_node:=false``: row_detector runs the U-Net
itself (no ``crop_row_mask`` topic, one ROS hop less).

It needs a sourced ROS workspace (rospy, roslaunch); the library itself never imports rospy.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from xmlrpc.client import ServerProxy

import cv2
import numpy as np
import rosgraph
import rospy
from geometry_msgs.msg import Twist
from rosbags.rosbag1 import Reader, Writer
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from croprow_ros1.control.params import d435i_k
from croprow_ros1.msg import CropRow
from croprow_ros1.nodes.ros_image import any_to_bgr8
from croprow_ros1.paths import SOURCE_ROOT
from croprow_ros1.perception.imageio import list_images

NODES = ('segmentation', 'row_detector', 'controller', 'row_state_machine')
IMAGE_TOPIC = '/camera/color/image_raw'
INFO_TOPIC = '/camera/color/camera_info'


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split('x'))
    except ValueError:
        raise ValueError(f"--size must be WxH (e.g. 640x480), got {text!r}") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise ValueError(f"--size {text}: width and height must be in 16..8192")
    return w, h


def field_frames(size: tuple[int, int] | None = None) -> list[np.ndarray]:
    """BGR field frames of the checkout's test/fixtures (CRDLD v1 val + v2 maize), resized."""
    frames = []
    for sub in ('crdld/image', 'maize'):
        folder = SOURCE_ROOT / 'test' / 'fixtures' / sub
        for p in (list_images(folder) if folder.is_dir() else []):
            bgr = cv2.imread(str(p), cv2.IMREAD_COLOR)
            if bgr is not None:
                frames.append(bgr if size is None else
                              cv2.resize(bgr, size, interpolation=cv2.INTER_AREA))
    if not frames:
        raise FileNotFoundError(f"no field frames under {SOURCE_ROOT / 'test' / 'fixtures'}; "
                                "pass --bag")
    return frames


def write_bag(path: str | Path, frames: list[np.ndarray], rate: float = 15.0,
              compressed: bool = True, seconds: float | None = None,
              topic: str = IMAGE_TOPIC, info_topic: str = INFO_TOPIC,
              frame_id: str = 'camera_color_optical_frame',
              start_ns: int = 1_700_000_000 * 10**9) -> int:
    """A ROS 1 bag (rosbags library) of ``frames`` at ``rate`` Hz with a CameraInfo per frame;
    compressed: sensor_msgs/CompressedImage JPEG on ``topic``/compressed. Returns the count."""
    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    Header, Time = T['std_msgs/msg/Header'], T['builtin_interfaces/msg/Time']
    Image, Compressed = T['sensor_msgs/msg/Image'], T['sensor_msgs/msg/CompressedImage']
    CameraInfo, Roi = T['sensor_msgs/msg/CameraInfo'], T['sensor_msgs/msg/RegionOfInterest']
    n = len(frames) if seconds is None else max(1, round(seconds * rate))
    path = Path(path)
    if path.exists():
        path.unlink()
    img_type = Compressed.__msgtype__ if compressed else Image.__msgtype__
    with Writer(path) as writer:
        img_conn = writer.add_connection(topic + ('/compressed' if compressed else ''), img_type,
                                         typestore=ts)
        info_conn = writer.add_connection(info_topic, CameraInfo.__msgtype__, typestore=ts)
        for i in range(n):
            bgr = frames[i % len(frames)]
            h, w = bgr.shape[:2]
            t_ns = start_ns + round(i * 1e9 / rate)
            header = Header(seq=i, stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9),
                            frame_id=frame_id)
            k = d435i_k(w, h)
            info = CameraInfo(header=header, height=h, width=w, distortion_model='plumb_bob',
                              D=np.zeros(5), K=np.array(k), R=np.eye(3).reshape(-1),
                              P=np.array([k[0], 0, k[2], 0, 0, k[4], k[5], 0, 0, 0, 1, 0],
                                         dtype=float),
                              binning_x=0, binning_y=0,
                              roi=Roi(x_offset=0, y_offset=0, height=0, width=0,
                                      do_rectify=False))
            writer.write(info_conn, t_ns, ts.serialize_ros1(info, CameraInfo.__msgtype__))
            if compressed:
                _, enc = cv2.imencode('.jpg', bgr, [cv2.IMWRITE_JPEG_QUALITY, 90])
                msg = Compressed(header=header, format='jpeg', data=enc.reshape(-1))
            else:
                msg = Image(header=header, height=h, width=w, encoding='bgr8', is_bigendian=0,
                            step=w * 3, data=np.ascontiguousarray(bgr).reshape(-1))
            writer.write(img_conn, t_ns, ts.serialize_ros1(msg, img_type))
    return n


def read_bag(path: str | Path):
    """(image messages as rospy sensor_msgs objects, camera_info or None, image topic) of a bag:
    the first sensor_msgs/Image or CompressedImage connection and the first CameraInfo."""
    classes = {'sensor_msgs/msg/Image': Image, 'sensor_msgs/msg/CompressedImage': CompressedImage}
    images, info, topic = [], None, None
    with Reader(path) as reader:
        img_conns = [c for c in reader.connections if c.msgtype in classes]
        if not img_conns:
            raise ValueError(f"{path}: no sensor_msgs/Image or CompressedImage topic")
        topic = img_conns[0].topic
        info_conns = [c for c in reader.connections if c.msgtype == 'sensor_msgs/msg/CameraInfo']
        for conn, _t, raw in reader.messages(connections=img_conns[:1] + info_conns[:1]):
            cls = classes.get(conn.msgtype, CameraInfo)
            # ROS 1 wire format == bag format: genpy deserialises it directly
            msg = cls().deserialize(bytes(raw))
            if cls is CameraInfo:
                info = info or msg
            else:
                images.append(msg)
    return images, info, topic


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _percentiles(values: list[float]) -> dict:
    if not values:
        return {'p50': None, 'p95': None, 'p99': None, 'mean': None, 'max': None, 'n': 0}
    a = np.asarray(values, dtype=float)
    return {'p50': round(float(np.percentile(a, 50)), 2), 'p95': round(float(np.percentile(a, 95)), 2),
            'p99': round(float(np.percentile(a, 99)), 2), 'mean': round(float(a.mean()), 2),
            'max': round(float(a.max()), 2), 'n': int(a.size)}


def _proc_cpu_s(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _proc_mem_mb(pid: int) -> tuple[float, float]:
    rss = hwm = math.nan
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            rss = int(line.split()[1]) / 1024.0
        elif line.startswith('VmHWM:'):
            hwm = int(line.split()[1]) / 1024.0
    return rss, hwm


def match_cmd_latencies(rows, follows, cmds, stamps: set, skew: float | None = None
                        ) -> list[float]:
    """Image stamp -> cmd_vel latencies [ms]. rows: (arrival, stamp) of CropRows; follows / cmds:
    (arrival, v, omega). For each row, the first follow twist after it, then the first cmd_vel
    at or after that follow equal to it (within 0.5 s). Each topic reaches the benchmark on its
    own connection, and the benchmark's own publishing holds its callbacks back, so a twist
    caused by a row can be recorded before that row (by 0.1-0.5 ms at 15 Hz, more at 30 Hz
    with 1280x720 frames); a twist up to ``skew`` [s] early still answers the row. Default:
    half the median interval between rows (at least 5 ms), so the previous row's twist never
    does; without it the next row's twist, one frame later, was matched instead."""
    if skew is None:
        gaps = np.diff([t for t, _ in rows])
        skew = max(0.005, 0.5 * float(np.median(gaps))) if len(gaps) else 0.005
    out = []
    fi = ci = 0
    for t_row, stamp in rows:
        if stamp not in stamps:
            continue
        while fi < len(follows) and follows[fi][0] < t_row - skew:
            fi += 1
        if fi >= len(follows) or follows[fi][0] - t_row > 0.5:
            continue
        t_f, v, w = follows[fi]
        fi += 1  # one follow twist answers one row
        while ci < len(cmds) and cmds[ci][0] < t_f - skew:
            ci += 1
        for t_c, cv, cw in cmds[ci:]:
            if t_c - t_f > 0.5:
                break
            if abs(cv - v) < 1e-6 and abs(cw - w) < 1e-6:
                out.append((max(t_c, t_row) - stamp) * 1e3)
                break
    return out


def run(bag: str | None = None, rate: float = 15.0, size: str = '640x480', seconds: float = 20.0,
        warmup: float = 3.0, compressed: bool = False, law: str = 'ibvs', threads: int = 2,
        in_process: bool = False, log=print) -> dict:
    """Run the benchmark; return the figures (the JSON of ``croprow bench --ros``)."""
    if not (0.5 <= rate <= 200):
        raise ValueError(f"--rate must be in 0.5..200 Hz, got {rate}")
    tmp = Path(tempfile.mkdtemp(prefix='croprow_bench_'))
    if bag is None:
        w, h = parse_size(size)
        bag = str(tmp / 'field.bag')
        n = write_bag(bag, field_frames((w, h)), rate=rate, compressed=compressed)
        log(f"bench --ros: wrote {bag} ({n} field frames {w}x{h}, "
            f"{'JPEG CompressedImage' if compressed else 'bgr8 Image'})")
    images, info, _ = read_bag(bag)
    if not images:
        raise ValueError(f"{bag}: no images")
    is_comp = hasattr(images[0], 'format')
    topic = IMAGE_TOPIC + ('/compressed' if is_comp else '')
    if info is None:
        hh, ww = any_to_bgr8(images[0]).shape[:2]
        info = CameraInfo(width=ww, height=hh, K=d435i_k(ww, hh))
    extra = ('segmentation_node:=false',) if in_process else ()
    launch, _ = launch_pipeline(topic, tmp, law=law, threads=threads, extra=extra, log=log)
    try:
        return _measure(launch, images, info, topic, rate, seconds, warmup, law, threads,
                        bag, log, is_comp, in_process)
    finally:
        stop(launch)


def launch_pipeline(topic: str, tmp: Path, law: str = 'ibvs', threads: int = 2, extra=(),
                    log=print):
    """``roslaunch -p PORT croprow_ros1 croprow_pipeline.launch`` on a free port, this process's
    ROS_MASTER_URI pointed at it; returns (Popen, env)."""
    port = _free_port()
    env = dict(os.environ, ROS_MASTER_URI=f'http://127.0.0.1:{port}',
               ROS_HOME=str(tmp / 'ros_home'), ROS_LOG_DIR=str(tmp / 'ros_home' / 'log'))
    cmd = ['roslaunch', '-p', str(port), 'croprow_ros1', 'croprow_pipeline.launch',
           f'image:={topic}', f'camera_info:={INFO_TOPIC}', f'law:={law}', f'threads:={threads}',
           'output:=log', *extra]
    log('launch: ' + ' '.join(cmd))
    launch = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                              stderr=open(tmp / 'roslaunch.err', 'w'))
    os.environ.update({k: env[k] for k in ('ROS_MASTER_URI', 'ROS_HOME', 'ROS_LOG_DIR')})
    return launch, env


def stop(launch) -> None:
    if launch.poll() is None:
        launch.send_signal(signal.SIGINT)
        try:
            launch.wait(timeout=20)
        except subprocess.TimeoutExpired:
            launch.kill()


def wait_for_pipeline(launch, topic: str, timeout: float = 60.0, in_process: bool = False):
    """Block until the master is up and the nodes subscribe (four, or three with the U-Net
    in row_detector); returns rosgraph.Master."""
    deadline = time.monotonic() + timeout
    while not rosgraph.is_master_online():
        if launch.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError('the pipeline launch did not start a master')
        time.sleep(0.2)
    master = rosgraph.Master('/croprow_tool')
    want = ({topic: '/row_detector'} if in_process else
            {topic: '/segmentation', '/crop_row_mask': '/row_detector'})
    want.update({'/crop_row': '/controller', '/cmd_vel_follow': '/row_state_machine'})
    while True:
        _, subs, _ = master.getSystemState()
        by = {t: set(n) for t, n in subs}
        if all(node in by.get(t, ()) for t, node in want.items()):
            return master
        if launch.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f'the pipeline nodes did not come up (have {by})')
        time.sleep(0.2)


def _measure(launch, images, info, topic, rate, seconds, warmup, law, threads, bag, log,
             is_comp, in_process=False) -> dict:
    master = wait_for_pipeline(launch, topic, in_process=in_process)
    nodes = NODES[1:] if in_process else NODES
    rospy.init_node('croprow_bench', anonymous=True, disable_signals=True)
    lock = threading.Lock()
    rec = {'crop_row': [], 'crop_row_mask': [], 'cmd_vel_follow': [], 'cmd_vel': []}

    def on_row(msg):
        with lock:
            rec['crop_row'].append((time.time(), msg.header.stamp.to_nsec()))

    def on_twist(name):
        def cb(msg):
            with lock:
                rec[name].append((time.time(), msg.linear.x, msg.angular.z))
        return cb

    rospy.Subscriber('/crop_row', CropRow, on_row, queue_size=1000, tcp_nodelay=True)
    rospy.Subscriber('/crop_row_mask', rospy.AnyMsg, lambda m: on_mask_any(m), queue_size=1000,
                     buff_size=2 ** 24)
    rospy.Subscriber('/cmd_vel_follow', Twist, on_twist('cmd_vel_follow'), queue_size=1000,
                     tcp_nodelay=True)
    rospy.Subscriber('/cmd_vel', Twist, on_twist('cmd_vel'), queue_size=1000, tcp_nodelay=True)

    def on_mask_any(m):  # only the stamp: header = seq (4 B), secs, nsecs
        buf = m._buff
        secs, nsecs = np.frombuffer(buf[4:12], '<u4')
        with lock:
            rec['crop_row_mask'].append((time.time(), int(secs) * 10**9 + int(nsecs)))

    pub = rospy.Publisher(topic, CompressedImage if is_comp else Image, queue_size=1)
    info_pub = rospy.Publisher(INFO_TOPIC, CameraInfo, queue_size=1)
    pids = {}
    for name in nodes:
        uri = master.lookupNode('/' + name)
        pids[name] = int(ServerProxy(uri).getPid('/croprow_bench')[2])
    time.sleep(1.0)  # connections

    period = 1.0 / rate
    stamps_measured: set = set()
    cpu0 = {}
    t_start = t_end = None
    total = warmup + seconds
    t0 = time.time()
    i = 0
    next_t = t0
    while True:
        now = time.time()
        if now - t0 >= total:
            break
        if t_start is None and now - t0 >= warmup:
            t_start = now
            cpu0 = {n: _proc_cpu_s(p) for n, p in pids.items()}
        msg = images[i % len(images)]
        stamp = rospy.Time.from_sec(now)
        msg.header.stamp = stamp
        msg.header.seq = i
        info.header.stamp = stamp
        info.header.frame_id = msg.header.frame_id or 'camera_color_optical_frame'
        info_pub.publish(info)
        pub.publish(msg)
        if t_start is not None:
            stamps_measured.add(stamp.to_nsec())
        i += 1
        next_t += period
        time.sleep(max(0.0, next_t - time.time()))
    t_end = time.time()
    cpu1 = {n: _proc_cpu_s(p) for n, p in pids.items()}
    mem = {n: _proc_mem_mb(p) for n, p in pids.items()}
    time.sleep(1.0)  # let the last frames through
    window = t_end - t_start
    with lock:
        rows = [r for r in rec['crop_row'] if r[1] in stamps_measured]
        masks = [m for m in rec['crop_row_mask'] if m[1] in stamps_measured]
        follows, cmds = list(rec['cmd_vel_follow']), list(rec['cmd_vel'])
    lat_row = [(t - s * 1e-9) * 1e3 for t, s in rows]
    lat_cmd = match_cmd_latencies([(t, s * 1e-9) for t, s in rows], follows, cmds,
                                  {s * 1e-9 for s in stamps_measured})

    def rate_of(events):
        return round(sum(1 for e in events if t_start <= e[0] <= t_end) / window, 2)

    frames_in = len(stamps_measured)
    res = {
        'config': {'bag': str(bag), 'rate_hz': rate, 'size': f'{images[0].width}x{images[0].height}'
                   if hasattr(images[0], 'width') else 'compressed', 'compressed': is_comp,
                   'seconds': round(window, 2), 'law': law, 'threads': threads,
                   'segmentation': 'in row_detector' if in_process else 'segmentation_node',
                   'nproc': os.cpu_count(), 'loadavg_1min': round(os.getloadavg()[0], 2)},
        'latency_ms': {'crop_row': _percentiles(lat_row), 'cmd_vel': _percentiles(lat_cmd)},
        'rates_hz': {topic: round(frames_in / window, 2), '/crop_row_mask': rate_of(masks),
                     '/crop_row': rate_of(rows), '/cmd_vel_follow': rate_of(follows),
                     '/cmd_vel': rate_of(cmds)},
        'frames_in': frames_in,
        'frames_segmented': len(rows) if in_process else len(masks),
        'frames_processed': len(rows),
        'dropped_frames': frames_in - len(rows),
        'rss_mb': {n: round(mem[n][0], 1) for n in nodes},
        'peak_rss_mb': {n: round(mem[n][1], 1) for n in nodes},
        'cpu_percent': {n: round(100.0 * (cpu1[n] - cpu0[n]) / window, 1) for n in nodes},
    }
    res['rss_mb']['total'] = round(sum(res['rss_mb'][n] for n in nodes), 1)
    res['cpu_percent']['total'] = round(sum(res['cpu_percent'][n] for n in nodes), 1)
    if images and hasattr(images[0], 'format'):
        hh, ww = any_to_bgr8(images[0]).shape[:2]
        res['config']['size'] = f'{ww}x{hh}'
    rospy.signal_shutdown('bench done')
    return res


def summary(res: dict) -> str:
    c, lr, lc = res['config'], res['latency_ms']['crop_row'], res['latency_ms']['cmd_vel']
    return (f"{c['size']} at {c['rate_hz']:g} Hz ({'compressed' if c['compressed'] else 'raw'}, "
            f"U-Net {c.get('segmentation', 'segmentation_node')}, "
            f"{c['seconds']:.0f} s, load {c['loadavg_1min']}): image->crop_row p50 {lr['p50']} / "
            f"p95 {lr['p95']} / p99 {lr['p99']} ms; image->cmd_vel p50 {lc['p50']} / p95 {lc['p95']} "
            f"/ p99 {lc['p99']} ms (n {lc['n']}); processed {res['frames_processed']}/"
            f"{res['frames_in']} ({res['rates_hz']['/crop_row']} Hz), dropped "
            f"{res['dropped_frames']}; RSS {res['rss_mb']['total']} MB, CPU "
            f"{res['cpu_percent']['total']} % of one core")


def main(args) -> int:
    res = run(bag=args.bag, rate=args.rate, size=args.size, seconds=args.seconds,
              compressed=args.compressed, law=args.law, threads=args.threads,
              in_process=getattr(args, 'in_process', False))
    print(summary(res))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(res, indent=1))
        print(f"-> {args.json}")
    return 0


