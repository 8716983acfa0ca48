"""``croprow replay``: the robot's view of a bag replayed through the whole launched pipeline.

Writes (or takes, ``--bag``) a ROS 1 bag of camera frames -- by default the CRDLD v2 field
frames of test/fixtures/crdld_v2 as JPEG sensor_msgs/CompressedImage with a CameraInfo each,
written with the rosbags library -- launches ``croprow_pipeline.launch`` on a private master,
plays the frames at ``--rate`` Hz (restamped with the wall clock) and records what comes out:
the overlay drawn on each camera frame (``overlay``, matched by stamp), ``crop_row``,
``cmd_vel`` and ``row_state``. Writes into ``--out``:

* ``robot_view.png`` -- contact sheet of the overlays, each with its state and command;
* ``robot_view.gif`` -- the overlays as an animation;
* ``timeline.png`` -- heading error, lateral offset, omega and state over time;
* ``timeline.csv`` -- one row per camera frame;
* optionally ``rviz.png`` -- a screenshot of rviz (``--rviz-screenshot``, under Xvfb).
"""

from __future__ import annotations

import csv
import math
import os
import shutil
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import rospy
from geometry_msgs.msg import Twist
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from croprow_ros1.control.params import d435i_k
from croprow_ros1.msg import CropRow, RowState
from croprow_ros1.nodes import bench_ros
from croprow_ros1.nodes.ros_image import any_to_bgr8, image_to_numpy
from croprow_ros1.paths import SOURCE_ROOT
from croprow_ros1.perception.imageio import list_images

STATES = ('WAITING', 'FOLLOWING', 'EXITING', 'HALTED', 'SAFE_STOP')


def v2_frames() -> list[np.ndarray]:
    folder = SOURCE_ROOT / 'test' / 'fixtures' / 'crdld_v2'
    files = list_images(folder) if folder.is_dir() else []
    frames = [f for f in (cv2.imread(str(p), cv2.IMREAD_COLOR) for p in files) if f is not None]
    if not frames:
        raise FileNotFoundError('no frames in test/fixtures/crdld_v2; pass --bag')
    return frames


def run(out: str | Path, bag: str | None = None, rate: float = 10.0, loops: int = 1,
        repeat: int = 5,
        law: str = 'ibvs', rviz_png: str | None = None, log=print) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix='croprow_replay_'))
    if bag is None:
        bag = str(out / 'field_v2.bag')
        n = bench_ros.write_bag(bag, v2_frames(), rate=rate, compressed=True)
        log(f'replay: wrote {bag} ({n} CRDLD v2 frames, JPEG CompressedImage + CameraInfo)')
    images, info, _ = bench_ros.read_bag(bag)
    is_comp = hasattr(images[0], 'format')
    topic = bench_ros.IMAGE_TOPIC + ('/compressed' if is_comp else '')
    if info is None:

        hh, ww = any_to_bgr8(images[0]).shape[:2]
        info = CameraInfo(width=ww, height=hh, K=d435i_k(ww, hh))
    xvfb = None
    extra = []
    if rviz_png:
        display = f':{90 + os.getpid() % 9}'
        xvfb = subprocess.Popen(['Xvfb', display, '-screen', '0', '1600x1000x24', '-nolisten', 'tcp'],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.environ['DISPLAY'] = display
        extra = ['rviz:=true']
    launch, _ = bench_ros.launch_pipeline(topic, tmp, law=law, threads=1, extra=extra, log=log)
    lock = threading.Lock()
    rec = {'overlay': {}, 'row': {}, 'cmd': [], 'state': []}
    try:
        bench_ros.wait_for_pipeline(launch, topic)
        rospy.init_node('croprow_replay', anonymous=True, disable_signals=True)

        def on_overlay(msg):
            with lock:
                rec['overlay'][msg.header.stamp.to_nsec()] = image_to_numpy(msg).copy()

        def on_row(msg):
            with lock:
                rec['row'][msg.header.stamp.to_nsec()] = (time.time(), msg)

        def on_cmd(msg):
            with lock:
                rec['cmd'].append((time.time(), msg.linear.x, msg.angular.z))

        def on_state(msg):
            with lock:
                rec['state'].append((time.time(), msg.state_name, msg.reason))

        rospy.Subscriber('/overlay', Image, on_overlay, queue_size=100, buff_size=2 ** 24)
        rospy.Subscriber('/crop_row', CropRow, on_row, queue_size=100)
        rospy.Subscriber('/cmd_vel', Twist, on_cmd, queue_size=1000)
        rospy.Subscriber('/row_state', RowState, on_state, queue_size=1000)
        pub = rospy.Publisher(topic, CompressedImage if is_comp else Image, queue_size=5)
        info_pub = rospy.Publisher(bench_ros.INFO_TOPIC, CameraInfo, queue_size=5)
        time.sleep(2.0)  # connections; the row detector subscribes the frames for the overlay
        # one lead frame so that the overlay's camera-frame subscription exists
        sent = []
        t0 = time.time()
        # each bag frame is held for `repeat` camera frames (a camera at `rate` Hz seeing the
        # scene for repeat / rate s): the state machine's watchdog sees a live camera
        total = [images[(i // repeat) % len(images)] for i in range(loops * len(images) * repeat)]
        for k, msg in enumerate([images[0], *total]):
            now = time.time()
            stamp = rospy.Time.from_sec(now)
            msg.header.stamp, msg.header.seq = stamp, k
            info.header.stamp, info.header.frame_id = stamp, msg.header.frame_id
            info_pub.publish(info)
            pub.publish(msg)
            if k > 0:
                sent.append((now - t0, stamp.to_nsec(), ((k - 1) // repeat) % len(images)))
            if rviz_png and k == len(total) * 2 // 3:
                time.sleep(1.0)
                _screenshot(os.environ['DISPLAY'], rviz_png, log)
            time.sleep(max(0.0, t0 + (k + 1) / rate - time.time()))
        time.sleep(2.0)
    finally:
        bench_ros.stop(launch)
        if xvfb is not None:
            xvfb.terminate()
            xvfb.wait(timeout=10)
        shutil.rmtree(tmp, ignore_errors=True)
    return _write(out, sent, rec, t0, repeat)


def read_xwd(data: bytes) -> np.ndarray:
    """BGR array of an X window dump (xwd -root: ZPixmap, 24/32 bits per pixel, TrueColor)."""
    hdr = np.frombuffer(data[:100], '>u4')
    header_size, pixmap_format, depth = int(hdr[0]), int(hdr[2]), int(hdr[3])
    width, height, byte_order = int(hdr[4]), int(hdr[5]), int(hdr[7])
    bpp, bpl, ncolors = int(hdr[11]), int(hdr[12]), int(hdr[19])
    if pixmap_format != 2 or bpp not in (24, 32) or depth < 24:
        raise ValueError(f'unsupported xwd: format {pixmap_format}, depth {depth}, {bpp} bpp')
    off = header_size + 12 * ncolors
    px = np.frombuffer(data[off:off + bpl * height], np.uint8).reshape(height, bpl)
    px = px[:, :width * (bpp // 8)].reshape(height, width, bpp // 8)
    if byte_order == 1:  # MSBFirst: xRGB
        px = px[:, :, ::-1]
    return np.ascontiguousarray(px[:, :, :3])  # LSBFirst: B, G, R(, x)


def _screenshot(display: str, png: str, log) -> None:

    xwd = subprocess.run(['xwd', '-root', '-silent', '-display', display], capture_output=True,
                         check=False)
    if xwd.returncode != 0 or not xwd.stdout:
        log(f'replay: xwd failed ({xwd.stderr.decode(errors="replace").strip()})')
        return
    Path(png).parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(png, read_xwd(xwd.stdout))
    log(f'replay: rviz screenshot -> {png}')


def _state_at(states, t):
    cur = ('WAITING', '')
    for ts, name, reason in states:
        if ts > t:
            break
        cur = (name, reason)
    return cur


def _cmd_after(cmds, t):
    for ts, v, w in cmds:
        if ts >= t:
            return v, w
    return math.nan, math.nan


def _write(out: Path, sent, rec, t0: float, repeat: int = 1) -> dict:
    import matplotlib  # lazy: plotting only here, and matplotlib.use('Agg') must run first

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from PIL import Image as PILImage

    rows = []
    tiles, sheet = [], {}
    for j, (t_rel, stamp, idx) in enumerate(sent):
        got = rec['row'].get(stamp)
        arrival, msg = got if got else (math.nan, None)
        state, reason = _state_at(rec['state'], arrival if got else t0 + t_rel)
        v, w = _cmd_after(rec['cmd'], arrival) if got else (math.nan, math.nan)
        valid = bool(msg.valid) if msg is not None else False
        rows.append({'t_s': round(t_rel, 3), 'frame': idx, 'processed': int(got is not None),
                     'valid': int(valid),
                     'heading_error_deg': round(math.degrees(msg.heading_error_rad), 2)
                     if valid else '',
                     'lateral_offset_px': round(msg.lateral_offset_px, 1) if valid else '',
                     'eor_detected': int(bool(msg.eor_detected)) if msg is not None else '',
                     'v': round(v, 3) if math.isfinite(v) else '',
                     'omega': round(w, 4) if math.isfinite(w) else '',
                     'state': state, 'reason': reason,
                     'latency_ms': round((arrival - stamp * 1e-9) * 1e3, 1) if got else ''})
        ov = rec['overlay'].get(stamp)
        if ov is not None:
            tile = cv2.resize(ov, (320, 320), interpolation=cv2.INTER_AREA)
            cv2.rectangle(tile, (0, 282), (319, 319), (0, 0, 0), -1)
            cv2.putText(tile, f't={t_rel:4.1f}s {state}', (6, 298), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                        (255, 255, 255), 1, cv2.LINE_AA)
            cv2.putText(tile, f'v={v:.2f} m/s  w={w:+.3f} rad/s' if math.isfinite(v) else 'no cmd',
                        (6, 314), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (200, 255, 200), 1, cv2.LINE_AA)
            tiles.append(tile)
            sheet[j // repeat] = tile  # the contact sheet: the last overlay of each scene
    with (out / 'timeline.csv').open('w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    if tiles:
        sheet = [sheet[k] for k in sorted(sheet)]
        cols = 6
        blank = np.zeros_like(tiles[0])
        grid = [sheet[i:i + cols] + [blank] * (cols - len(sheet[i:i + cols]))
                for i in range(0, len(sheet), cols)]
        cv2.imwrite(str(out / 'robot_view.png'), np.vstack([np.hstack(g) for g in grid]))
        frames = [PILImage.fromarray(cv2.cvtColor(t, cv2.COLOR_BGR2RGB)) for t in tiles]
        frames[0].save(out / 'robot_view.gif', save_all=True, append_images=frames[1:],
                       duration=int(1000 / max(1.0, len(tiles) / max(1e-9, sent[-1][0] - sent[0][0]))),
                       loop=0)
    # timeline plot
    tt = [r['t_s'] for r in rows]

    def col(k):
        return [r[k] if r[k] != '' else np.nan for r in rows]

    st = [(ts - t0, n) for ts, n, _ in rec['state'] if ts - t0 >= -0.5]
    st_t = [t for t, _ in st]
    st_v = [STATES.index(n) if n in STATES else np.nan for _, n in st]
    cmd = [(ts - t0, w) for ts, _, w in rec['cmd'] if ts - t0 >= -0.5]
    cmd_t = [t for t, _ in cmd]
    cmd_w = [w for _, w in cmd]
    fig, ax = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    ax[0].plot(tt, col('heading_error_deg'), 'o-', color='tab:green')
    ax[0].set_ylabel('heading error [deg]')
    ax[1].plot(tt, col('lateral_offset_px'), 'o-', color='tab:blue')
    ax[1].set_ylabel('offset [scan px]')
    ax[2].step(cmd_t, cmd_w, where='post', color='tab:red')
    ax[2].set_ylabel('cmd_vel omega [rad/s]')
    ax[3].step(st_t, st_v, where='post', color='k')
    ax[3].set_yticks(range(len(STATES)))
    ax[3].set_yticklabels(STATES)
    ax[3].set_ylabel('state')
    ax[3].set_xlabel('time since the first frame [s]')
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle('croprow replay: CRDLD v2 frames through the launched pipeline')
    fig.tight_layout()
    fig.savefig(out / 'timeline.png', dpi=100)
    plt.close(fig)
    n_valid = sum(r['valid'] for r in rows)
    return {'frames': len(rows), 'processed': sum(r['processed'] for r in rows),
            'valid': n_valid, 'overlays': len(tiles),
            'states': sorted({r['state'] for r in rows}),
            'files': [str(out / n) for n in ('robot_view.png', 'robot_view.gif', 'timeline.png',
                                              'timeline.csv')]}


def main(args) -> int:
    res = run(args.out, bag=args.bag, rate=args.rate, loops=args.loops, repeat=args.repeat,
              law=args.law,
              rviz_png=args.rviz_screenshot)
    print(f"replay: {res['processed']}/{res['frames']} frames processed, {res['valid']} with a "
          f"row, {res['overlays']} overlays; states {', '.join(res['states'])}")
    for f in res['files'] + ([args.rviz_screenshot] if args.rviz_screenshot else []):
        print(f'  {f}')
    return 0
