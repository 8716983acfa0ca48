"""Row detector node: camera image (or crop-row mask) -> croprow_ros1/CropRow + overlay image.

Detector ``exg`` (excess-green baseline) and ``unet`` (U-Net segmentation in-process + triangle
scan) read ``image``; ``mask`` reads ``crop_row_mask`` (mono8 from segmentation_node). Publishes
``crop_row`` (croprow_ros1/CropRow, end-of-row filtered, the tracked row: perception.tracking) and
``overlay`` (bgr8, 512 x 512) with the input header; service ``~reset`` (std_srvs/Empty) clears the
end-of-row filter and the row track between rows. The
algorithms live in the library (``croprow_ros1.perception``: ``pipeline.RowPerception``, ``scan``,
``eor``, ``overlay``); this module only converts messages.
"""

from __future__ import annotations

import collections
import threading
from dataclasses import dataclass

import numpy as np
import rospy
from sensor_msgs.msg import Image
from std_srvs.srv import Empty, EmptyResponse

from croprow_ros1 import SCAN_SIZE
from croprow_ros1.cfg import RowDetectorConfig
from croprow_ros1.msg import CropRow
from croprow_ros1.nodes import _live, _params
from croprow_ros1.nodes._live import Health, InputStats, LiveParams
from croprow_ros1.nodes.image_input import ImageInput, image_transport_param, input_timeout_param
from croprow_ros1.nodes.ros_image import any_to_bgr8, detection_to_msg, numpy_to_image, to_mask
from croprow_ros1.params import derived, param
from croprow_ros1.perception.detection import RowDetection
from croprow_ros1.perception.eor import EorParams
from croprow_ros1.perception.overlay import draw_overlay
from croprow_ros1.perception.pipeline import (
    DETECTORS,
    NODES_ANCHOR_PEAKS,
    UNET_REFINE_PX,
    PerceptionConfig,
    RowPerception,
    model_description,
)
from croprow_ros1.perception.scan import ScanParams, prepare_mask
from croprow_ros1.perception.tracking import TrackParams


@dataclass(frozen=True)
class RowDetectorParams:
    """Private (~) parameters of row_detector_node (ranges, units: the library fields')."""

    detector: str = param('exg', "'exg' or 'unet' (on `image`), 'mask' (triangle scan on "
                                 "`crop_row_mask`)", choices=DETECTORS)
    model: str = param('', "unet: model file or folder; '' = the shipped model", 'path')
    backend: str = derived(PerceptionConfig, 'backend')
    threads: int = derived(PerceptionConfig, 'threads')
    queue_size: int = _params.queue_size(1)
    publish_overlay: bool = param(True, "publish the `overlay` debug image (computed only while "
                                        "someone subscribes)")
    warn_period: float = _params.warn_period()
    anchor_threshold: float = derived(ScanParams, 'anchor_threshold')
    roi_scale: float = derived(ScanParams, 'roi_scale')
    max_shifts: int = derived(ScanParams, 'max_shifts')
    eor_method: str = derived(ScanParams, 'eor_method')
    anchor_peaks: int = derived(ScanParams, 'anchor_peaks', default=NODES_ANCHOR_PEAKS)
    refine_px: float = derived(ScanParams, 'refine_px', default=UNET_REFINE_PX)
    mask_level: float = derived(ScanParams, 'mask_level')
    wide_search: bool = derived(ScanParams, 'wide_search', default=True)
    eor_alpha: float = derived(EorParams, 'alpha')
    eor_band_start: float = derived(EorParams, 'band_start')
    eor_band_end: float = derived(EorParams, 'band_end')
    eor_reset_after: int = derived(EorParams, 'reset_after')
    track: bool = param(True, "follow the same row over frames (perception.tracking): crop_row "
                              "carries the tracked row, raw_* the frame's own scan")
    track_gate_px: float = derived(TrackParams, 'gate_px')
    image_transport: str = image_transport_param('exg/unet, and the overlay frames of mask: ')
    input_timeout: float = input_timeout_param('image (mask for detector mask)')

    def __post_init__(self):
        _params.validate(self)
        self.scan_params()
        self.eor_params()
        self.track_params()

    def scan_params(self) -> ScanParams:
        return _params.build(self, ScanParams)

    def eor_params(self) -> EorParams:
        return _params.build(self, EorParams)

    def track_params(self) -> TrackParams | None:
        return _params.build(self, TrackParams) if self.track else None

    def perception_config(self) -> PerceptionConfig:
        return _params.build(self, PerceptionConfig, detector=self.detector,
                             model=self.model or None, scan=self.scan_params(),
                             track=self.track_params())

    @property
    def input_topic(self) -> str:
        return 'crop_row_mask' if self.detector == 'mask' else 'image'

    @classmethod
    def from_dict(cls, values: dict) -> RowDetectorParams:
        """Build from a {name: value} dict (e.g. rospy.get_param('~')), type-checked."""
        return _params.from_dict(cls, values)


class RowDetector:
    """ROS-free core of the node: one input message in, (RowDetection, overlay bgr array) out."""

    def __init__(self, params: RowDetectorParams, perception=None):
        self.params = params
        self._scan_params = params.scan_params()
        self.perception = perception or RowPerception(params.perception_config(),
                                                      params.eor_params())
        self._lock = threading.Lock()

    @property
    def eor(self):
        return self.perception.eor

    def reset(self) -> None:
        """Forget the end-of-row state and the row track (between rows)."""
        with self._lock:
            self.perception.reset()

    def set_params(self, params: RowDetectorParams) -> None:
        """New scan and end-of-row parameters (live tuning); the filter's value stays."""
        scan, eor = params.scan_params(), params.eor_params()
        with self._lock:
            self.params, self._scan_params = params, scan
            self.perception.config.scan = scan
            if self.perception.tracker is not None:
                self.perception.tracker.scan = scan
            self.perception.eor.params = eor

    def process(self, msg, want_overlay: bool = True, frame=None):
        """Return (RowDetection, overlay or None); raises ValueError on an unusable message.

        The detection's ``eor_filtered``/``eor_detected`` come from the end-of-row filter; the
        overlay is 512 x 512 bgr8 (croprow_ros1.perception.overlay.draw_overlay). ``frame``
        (detector mask): the camera frame (BGR) the mask was segmented from, drawn under the
        overlay (black without it)."""
        if self.params.detector == 'mask':
            mask = prepare_mask(to_mask(msg))
            base = frame
            with self._lock:
                det = self.perception.process_mask(mask)
        else:
            base = any_to_bgr8(msg)
            with self._lock:
                mask, det = self.perception.process(base)
        overlay = None
        if want_overlay:
            if base is None:
                base = np.zeros((SCAN_SIZE, SCAN_SIZE, 3), np.uint8)
            overlay = draw_overlay(base, mask, det, self._scan_params)
        return det, overlay


class RowDetectorNode:
    """The rospy driver: parameters, subscriber, publishers, ~reset service, live tuning,
    /diagnostics."""

    def __init__(self):
        self.params = _params.load(RowDetectorParams, 'row_detector')
        self.core = RowDetector(self.params)  # loads the model (unet) before subscribing
        self.row_pub = rospy.Publisher('crop_row', CropRow, queue_size=10)
        self.overlay_pub = rospy.Publisher('overlay', Image, queue_size=2)
        self.reset_srv = rospy.Service('~reset', Empty, self.on_reset)
        topic = self.params.input_topic
        self.model = (model_description(self.core.perception) if self.params.detector != 'mask'
                      else 'triangle scan')
        self.inputs = InputStats()
        self.last = RowDetection.invalid()
        self.live = LiveParams('row_detector', RowDetectorConfig, self.params, self.reconfigure)
        self.health = Health('row_detector', 'crop_row', self.fill_diagnostics)
        mask = self.params.detector == 'mask'
        # detector mask: the camera frames matched by stamp under the overlay (while watched)
        self._frames = collections.deque(maxlen=30)
        self._frames_lock = threading.Lock()
        self._frame_input = None
        self.input = ImageInput('row_detector', topic, self.callback,
                                'raw' if mask else self.params.image_transport,
                                self.params.queue_size, timeout=self.params.input_timeout,
                                what='mask' if mask else 'image')
        rospy.loginfo('row_detector: detector=%s (%s), input %s (%s) -> %s, %s',
                      self.params.detector, self.model, self.input.topic, self.input.describe(),
                      rospy.resolve_name('crop_row'), rospy.resolve_name('overlay'))

    def on_reset(self, _req):
        self.core.reset()
        rospy.loginfo('row_detector: end-of-row filter and row track reset')
        return EmptyResponse()

    def _frames_for_overlay(self, want: bool) -> None:
        """Detector mask: subscribe the camera (``image``) only while the overlay is watched."""
        if want and self._frame_input is None:
            self._frame_input = ImageInput('row_detector', 'image', self._on_frame,
                                           self.params.image_transport, queue_size=2,
                                           timeout=self.params.input_timeout,
                                           what='camera frame for the overlay')
        elif not want and self._frame_input is not None:
            self._frame_input.unregister()
            self._frame_input = None
            with self._frames_lock:
                self._frames.clear()

    def _on_frame(self, msg):
        with self._frames_lock:
            self._frames.append(msg)

    def _frame_for(self, stamp):
        """BGR of the buffered camera frame with this stamp, else the newest one before it
        (within 0.2 s), else None."""
        with self._frames_lock:
            frames = list(self._frames)
        best = None
        for f in frames:
            dt = (stamp - f.header.stamp).to_sec()
            if dt == 0.0:
                best = f
                break
            if 0.0 < dt <= 0.2 and (best is None or f.header.stamp > best.header.stamp):
                best = f
        if best is None:
            return None
        try:
            return any_to_bgr8(best)
        except ValueError:
            return None

    def callback(self, msg):
        want_overlay = self.params.publish_overlay and self.overlay_pub.get_num_connections() > 0
        frame = None
        if self.params.detector == 'mask':
            self._frames_for_overlay(want_overlay)
            if want_overlay:
                frame = self._frame_for(msg.header.stamp)
        try:
            det, overlay = self.core.process(msg, want_overlay, frame)
        except Exception as exc:  # a bad frame must not kill the node: invalid row instead
            rospy.logwarn_throttle(self.params.warn_period,
                                   'row_detector: cannot use image (%s: %s)',
                                   type(exc).__name__, exc)
            det, overlay = RowDetection.invalid(), None
        self.row_pub.publish(detection_to_msg(det, msg.header))
        self.inputs.add(rospy.get_time(), _live.latency(msg.header.stamp), bool(det.valid))
        self.last = det
        if overlay is not None:
            try:
                self.overlay_pub.publish(numpy_to_image(overlay, 'bgr8', msg.header))
            except ValueError as exc:
                rospy.logwarn_throttle(self.params.warn_period, 'row_detector: overlay: %s', exc)


    def reconfigure(self, params: RowDetectorParams) -> None:
        self.params = params
        self.core.set_params(params)

    def fill_diagnostics(self, stat) -> None:
        s = self.inputs.summary(rospy.get_time())
        det = self.last
        _live.fill_input(stat, self.params.input_topic, s, {
            'detector': self.params.detector, 'model': self.model,
            'last row': (f'theta {det.heading_error_deg:+.1f} deg, dP {det.lateral_offset_px:+.0f} px, '
                         f'confidence {det.confidence:.2f}' if det.valid else 'invalid'),
            'shifts': det.shifts, 'eor_filtered [px]': f'{det.eor_filtered:.1f}',
            'eor_detected': det.eor_detected, 'frames': self.inputs.total})


def main(argv=None):
    _params.run_node('row_detector', RowDetectorNode, argv)


__all__ = ['RowDetector', 'RowDetectorNode', 'RowDetectorParams', 'draw_overlay', 'main']
