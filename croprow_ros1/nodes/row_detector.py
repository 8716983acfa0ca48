"""Row detector node: camera image (or crop-row mask) -> croprow_ros1/CropRow + overlay image.

Subscribes ``image`` (sensor_msgs/Image, detector ``exg``) or ``crop_row_mask`` (mono8,
detector ``mask``); publishes ``crop_row`` (croprow_ros1/CropRow) and ``overlay`` (bgr8) with the
input header. The algorithms live in the library (``croprow_ros1.baseline_exg``,
``croprow_ros1.scan``, ``croprow_ros1.eor``); this module only converts messages.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, fields

import numpy as np

from croprow_ros1 import SCAN_SIZE
from croprow_ros1.detection import RowDetection
from croprow_ros1.eor import EndOfRowFilter, EorParams
from croprow_ros1.ros_image import detection_to_msg, numpy_to_image, to_bgr8, to_mask

DETECTORS = ('exg', 'mask')


@dataclass(frozen=True)
class RowDetectorParams:
    """Private (~) parameters of row_detector_node. Units in brackets."""

    detector: str = 'exg'            # 'exg' (excess-green baseline on `image`) or 'mask'
    queue_size: int = 1              # input subscriber queue [messages], >= 1
    publish_overlay: bool = True     # publish the `overlay` debug image
    warn_period: float = 5.0         # minimum period of repeated warnings [s], > 0
    anchor_threshold: float = 40.0   # mask detector: min best anchor column sum [mask px], >= 0
    roi_scale: float = 0.2           # mask detector: anchor ROI height s [fraction of H], (0, 1/3]
    max_shifts: int = 2              # mask detector: anchor ROI shifts n_max, 0..2
    eor_alpha: float = 0.8           # EOR complementary filter weight of the old value, [0, 1)
    eor_band_start: float = 0.4      # exit band start [fraction of H], [0, 1)
    eor_band_end: float = 0.6        # exit band end [fraction of H], (band_start, 1]
    eor_reset_after: int = 5         # frames with n = 0 after which the EOR filter forgets, >= 1

    def __post_init__(self):
        if self.detector not in DETECTORS:
            raise ValueError(f"~detector must be one of {DETECTORS}, got {self.detector!r}")
        if self.queue_size < 1:
            raise ValueError(f"~queue_size must be >= 1, got {self.queue_size}")
        if not (self.warn_period > 0 and math.isfinite(self.warn_period)):
            raise ValueError(f"~warn_period must be a finite number > 0, got {self.warn_period}")
        # The library dataclasses validate the rest (and name the offending field).
        self.scan_params()
        self.eor_params()

    def scan_params(self):
        from croprow_ros1.scan import ScanParams

        return ScanParams(roi_scale=self.roi_scale, anchor_threshold=self.anchor_threshold,
                          max_shifts=self.max_shifts)

    def eor_params(self) -> EorParams:
        return EorParams(alpha=self.eor_alpha, band_start=self.eor_band_start,
                         band_end=self.eor_band_end, reset_after=self.eor_reset_after)

    @classmethod
    def from_dict(cls, values: dict) -> RowDetectorParams:
        """Build from a {name: value} dict (e.g. rospy.get_param('~')), type-checked."""
        kwargs = {}
        for f in fields(cls):
            if f.name not in values:
                continue
            value, kind = values[f.name], type(f.default)
            if kind is bool:
                if not isinstance(value, bool):
                    raise ValueError(f"~{f.name} must be a bool, got {value!r}")
            elif kind is int:
                if isinstance(value, bool) or not isinstance(value, int):
                    raise ValueError(f"~{f.name} must be an integer, got {value!r}")
            elif kind is float:
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ValueError(f"~{f.name} must be a number, got {value!r}")
                value = float(value)
            elif kind is str and not isinstance(value, str):
                raise ValueError(f"~{f.name} must be a string, got {value!r}")
            kwargs[f.name] = value
        return cls(**kwargs)


class RowDetector:
    """ROS-free core of the node: one input message in, (RowDetection, overlay bgr array) out."""

    def __init__(self, params: RowDetectorParams):
        self.params = params
        self.eor = EndOfRowFilter(params.eor_params())
        self._scan_params = params.scan_params() if params.detector == 'mask' else None
        if params.detector == 'exg':
            from croprow_ros1.baseline_exg import detect_exg

            self._detect = detect_exg
        else:
            from croprow_ros1.scan import triangle_scan

            self._detect = lambda mask: triangle_scan(mask, self._scan_params)

    def process(self, msg, want_overlay: bool = True):
        """Return (RowDetection, overlay or None); raises ValueError on an unusable message."""
        if self.params.detector == 'exg':
            image = to_bgr8(msg)
            base = image
        else:
            image = to_mask(msg)
            base = None
        det = self._detect(image)
        self.eor.update(det)
        overlay = None
        if want_overlay:
            if base is None:
                base = mask_to_bgr(image)
            overlay = draw_overlay(base, det, self.params.roi_scale)
        return det, overlay


def mask_to_bgr(mask: np.ndarray) -> np.ndarray:
    """Green tint of a mask (uint8 0..255 or float 0..1) as a bgr8 image."""
    m = np.asarray(mask, dtype=np.float32)
    if m.size and float(np.nanmax(m)) <= 1.0:
        m = m * 255.0
    g = np.clip(np.nan_to_num(m), 0, 255).astype(np.uint8)
    out = np.zeros((*g.shape, 3), np.uint8)
    out[..., 1] = g
    return out


def draw_overlay(bgr: np.ndarray, det: RowDetection, roi_scale: float = 0.2) -> np.ndarray:
    """Draw the detected row (red), anchor ROI (yellow) and filtered EOR (magenta) on a copy."""
    import cv2

    out = np.ascontiguousarray(bgr).copy()
    h, w = out.shape[:2]
    sx, sy = w / float(det.width or SCAN_SIZE), h / float(det.height or SCAN_SIZE)
    thick = max(1, round(min(h, w) / 200))
    band = roi_scale * (det.height or SCAN_SIZE) * sy
    n = min(int(det.shifts), 2)
    cv2.rectangle(out, (0, int(n * band)), (w - 1, int((n + 1) * band)), (0, 255, 255), thick)
    if det.valid:
        a = (round(float(det.anchor_x) * sx), round(float(det.anchor_y) * sy))
        b = (round(float(det.bottom_x) * sx), round(float(det.bottom_y) * sy))
        cv2.line(out, a, b, (0, 0, 255), 2 * thick, cv2.LINE_AA)
        cv2.circle(out, a, 3 * thick, (0, 0, 255), -1)
    if math.isfinite(det.eor_filtered):
        y = round(float(det.eor_filtered) * sy)
        cv2.line(out, (0, y), (w - 1, y), (255, 0, 255), thick)
    cv2.line(out, (w // 2, h - 1), (w // 2, h - 1 - 10 * thick), (255, 255, 255), thick)
    return out


class RowDetectorNode:
    """The rospy driver: parameters, subscriber, publishers."""

    def __init__(self):
        import rospy
        from sensor_msgs.msg import Image

        from croprow_ros1.msg import CropRow

        self._rospy = rospy
        values = rospy.get_param('~', {})
        known = {f.name for f in fields(RowDetectorParams)}
        for name in sorted(set(values) - known):
            rospy.logwarn('row_detector: unknown parameter ~%s ignored (known: %s)',
                          name, ', '.join(sorted(known)))
        self.params = RowDetectorParams.from_dict(values)
        self.core = RowDetector(self.params)
        self.row_pub = rospy.Publisher('crop_row', CropRow, queue_size=10)
        self.overlay_pub = rospy.Publisher('overlay', Image, queue_size=2)
        topic = 'image' if self.params.detector == 'exg' else 'crop_row_mask'
        self.sub = rospy.Subscriber(topic, Image, self.callback, queue_size=self.params.queue_size,
                                    buff_size=2 ** 24)
        rospy.loginfo('row_detector: detector=%s, input %s', self.params.detector,
                      rospy.resolve_name(topic))

    def callback(self, msg):
        rospy = self._rospy
        want_overlay = self.params.publish_overlay and self.overlay_pub.get_num_connections() > 0
        try:
            det, overlay = self.core.process(msg, want_overlay)
        except Exception as exc:
            rospy.logwarn_throttle(self.params.warn_period,
                                   'row_detector: cannot use image (%s: %s)',
                                   type(exc).__name__, exc)
            det, overlay = RowDetection.invalid(), None
        self.row_pub.publish(detection_to_msg(det, msg.header))
        if overlay is not None:
            try:
                self.overlay_pub.publish(numpy_to_image(overlay, 'bgr8', msg.header))
            except ValueError as exc:
                rospy.logwarn_throttle(self.params.warn_period, 'row_detector: overlay: %s', exc)


def main(argv=None):
    import rospy

    rospy.init_node('row_detector', argv=argv)
    try:
        RowDetectorNode()
    except (ValueError, ImportError) as exc:
        rospy.logfatal('row_detector: %s', exc)
        sys.exit(1)
    rospy.spin()


__all__ = ['RowDetector', 'RowDetectorNode', 'RowDetectorParams', 'draw_overlay', 'main']
