#!/usr/bin/env python3
"""Install-space check: feed the launched pipeline camera frames, expect rows and a moving cmd_vel.

Run by test/install/install_space_test.sh with the runtime venv's python and only the install
space sourced (the source tree hidden). Publishes the images of --images (bgr8) and a matching
camera_info at --rate Hz, in a loop, until --min-valid valid crop_row messages and one cmd_vel with
v > 0 (the state machine FOLLOWING) arrived, or --timeout [s] passed. Prints the counts and the
module paths it used; exit status 0 on success, 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--images', required=True)
    ap.add_argument('--rate', type=float, default=10.0)
    ap.add_argument('--min-valid', type=int, default=5)
    ap.add_argument('--timeout', type=float, default=90.0)
    ap.add_argument('--compressed', action='store_true',
                    help='publish sensor_msgs/CompressedImage (JPEG) on IMAGE/compressed')
    a = ap.parse_args([x for x in sys.argv[1:] if ':=' not in x])

    import cv2
    import numpy as np
    import rospy
    from croprow_ros1.msg import CropRow
    from geometry_msgs.msg import Twist
    from sensor_msgs.msg import CameraInfo, CompressedImage, Image

    import croprow_ros1
    from croprow_ros1.control.params import d435i_k

    print('check_install: croprow_ros1 from', Path(croprow_ros1.__file__).parent, flush=True)
    rospy.init_node('check_install', anonymous=True)
    frames = []
    for p in sorted(Path(a.images).glob('*.jpg')):
        bgr = cv2.imread(str(p), cv2.IMREAD_COLOR)
        if bgr is not None:
            frames.append(bgr)
    if not frames:
        print('check_install: no images in', a.images)
        return 1
    counts = {'crop_row': 0, 'valid': 0, 'cmd_vel': 0, 'moving': 0}

    def on_row(msg):
        counts['crop_row'] += 1
        counts['valid'] += bool(msg.valid)

    def on_cmd(msg):
        counts['cmd_vel'] += 1
        counts['moving'] += msg.linear.x > 0.0

    rospy.Subscriber('/crop_row', CropRow, on_row, queue_size=100)
    rospy.Subscriber('/cmd_vel', Twist, on_cmd, queue_size=100)
    if a.compressed:
        img_pub = rospy.Publisher('/camera/color/image_raw/compressed', CompressedImage, queue_size=1)
    else:
        img_pub = rospy.Publisher('/camera/color/image_raw', Image, queue_size=1)
    info_pub = rospy.Publisher('/camera/color/camera_info', CameraInfo, queue_size=1)
    deadline = time.monotonic() + a.timeout
    i = 0
    while not rospy.is_shutdown() and time.monotonic() < deadline:
        if counts['valid'] >= a.min_valid and counts['moving'] >= 1:
            break
        bgr = frames[i % len(frames)]
        h, w = bgr.shape[:2]
        stamp = rospy.Time.now()
        info = CameraInfo()
        info.header.stamp, info.header.frame_id = stamp, 'camera_color_optical_frame'
        info.width, info.height = w, h
        info.K = d435i_k(w, h)
        info_pub.publish(info)
        if a.compressed:
            msg = CompressedImage()
            msg.format = 'jpeg'
            msg.data = cv2.imencode('.jpg', bgr)[1].tobytes()
        else:
            msg = Image()
            msg.height, msg.width, msg.encoding, msg.step = h, w, 'bgr8', w * 3
            msg.data = np.ascontiguousarray(bgr).tobytes()
        msg.header.stamp, msg.header.frame_id = stamp, 'camera_color_optical_frame'
        img_pub.publish(msg)
        i += 1
        time.sleep(1.0 / a.rate)
    ok = counts['valid'] >= a.min_valid and counts['moving'] >= 1
    print(f"check_install: {i} frames sent; {counts['crop_row']} crop_row ({counts['valid']} valid), "
          f"{counts['cmd_vel']} cmd_vel ({counts['moving']} with v > 0): {'OK' if ok else 'FAILED'}",
          flush=True)
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
