"""Row detector node: camera image (or crop-row mask) -> croprow_ros1/CropRow + overlay image.

Detector ``exg`` (excess-green baseline) and ``unet`` (U-Net segmentation in-process + triangle
scan) read ``image``; ``mask`` reads ``crop_row_mask`` (mono8 from segmentation_node). Publishes
``crop_row`` (croprow_ros1/CropRow, end-of-row filtered) and ``overlay`` (bgr8, 512 x 512) with the
input header; service ``~reset`` (std_srvs/Empty) clears the end-of-row filter between rows. The
algorithms live in the library (``croprow_ros1.perception``: ``pipeline.RowPerception``, ``scan``,
``eor``, ``overlay``); this module only converts messages.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from croprow_ros1 import SCAN_SIZE
from croprow_ros1.nodes import _params
from croprow_ros1.nodes.ros_image import detection_to_msg, numpy_to_image, to_bgr8, to_mask
from croprow_ros1.perception.detection import RowDetection
from croprow_ros1.perception.eor import EorParams
from croprow_ros1.perception.overlay import draw_overlay
from croprow_ros1.perception.pipeline import UNET_REFINE_PX
from croprow_ros1.perception.scan import ScanParams
from croprow_ros1.perception.tracking import TrackParams

DETECTORS = ('exg', 'unet', 'mask')
BACKENDS = ('onnx', 'torch')


@dataclass(frozen=True)
class RowDetectorParams:
    """Private (~) parameters of row_detector_node. Units in brackets."""

    detector: str = 'exg'            # 'exg' or 'unet' (on `image`), 'mask' (on `crop_row_mask`)
    model: str = ''                  # unet: model file or folder; '' = the shipped model
    backend: str = 'onnx'            # unet: 'onnx' or 'torch'
    threads: int = 2                 # unet: inference threads, 1..64
    queue_size: int = 1              # input subscriber queue [messages], >= 1
    publish_overlay: bool = True     # publish the `overlay` debug image
    warn_period: float = 5.0         # minimum period of repeated warnings [s], > 0
    anchor_threshold: float = 40.0   # unet/mask: min best anchor column sum [mask px], >= 0
    roi_scale: float = 0.2           # unet/mask: anchor ROI height s [fraction of H], (0, 1/3]
    max_shifts: int = 2              # unet/mask: anchor ROI shifts n_max, 0..2
    eor_method: str = ScanParams.eor_method  # unet/mask: end-of-row row: 'edge' or 'argmax' (paper)
    anchor_peaks: int = ScanParams.anchor_peaks  # unet/mask: 1 = paper's argmax anchor; k > 1:
    #                                  the central line among the k strongest anchor peaks
    refine_px: float = UNET_REFINE_PX  # unet/mask: refit the row within this band [px], >= 0;
    #                                  0 = the paper's scan
    eor_alpha: float = 0.8           # EOR complementary filter weight of the old value, [0, 1)
    eor_band_start: float = 0.4      # exit band start [fraction of H], [0, 1)
    eor_band_end: float = 0.6        # exit band end [fraction of H], (band_start, 1]
    eor_reset_after: int = 5         # frames with n = 0 after which the EOR filter forgets, >= 1
    track: bool = True               # follow the same row over frames (perception.tracking); the
    #                                  published row is the tracked one, raw_* the frame's own scan
    track_gate_px: float = TrackParams.gate_px  # a frame's row continues the track when both ends
    #                                  are this close to it [scan px], > 0

    def __post_init__(self):
        if self.detector not in DETECTORS:
            raise ValueError(f"~detector must be one of {DETECTORS}, got {self.detector!r}")
        if self.backend not in BACKENDS:
            raise ValueError(f"~backend must be one of {BACKENDS}, got {self.backend!r}")
        if not 1 <= self.threads <= 64:
            raise ValueError(f"~threads must be in 1..64, got {self.threads}")
        if self.queue_size < 1:
            raise ValueError(f"~queue_size must be >= 1, got {self.queue_size}")
        if not (self.warn_period > 0 and math.isfinite(self.warn_period)):
            raise ValueError(f"~warn_period must be a finite number > 0, got {self.warn_period}")
        # The library dataclasses validate the rest; name the parameter in their message.
        for make, names in ((self.scan_params,
                             'roi_scale/anchor_threshold/max_shifts/eor_method/anchor_peaks/'
                             'refine_px'),
                            (self.eor_params, 'eor_alpha/eor_band_start/eor_band_end/'
                                              'eor_reset_after'),
                            (self.track_params, 'track_gate_px')):
            try:
                make()
            except ValueError as exc:
                raise ValueError(f"~{names}: {exc}") from None

    def scan_params(self) -> ScanParams:
        return ScanParams(roi_scale=self.roi_scale, anchor_threshold=self.anchor_threshold,
                          max_shifts=self.max_shifts, eor_method=self.eor_method,
                          anchor_peaks=self.anchor_peaks, refine_px=self.refine_px)

    def eor_params(self) -> EorParams:
        return EorParams(alpha=self.eor_alpha, band_start=self.eor_band_start,
                         band_end=self.eor_band_end, reset_after=self.eor_reset_after)

    def track_params(self) -> TrackParams | None:
        return TrackParams(gate_px=self.track_gate_px) if self.track else None

    def perception_config(self):
        from croprow_ros1.perception.pipeline import PerceptionConfig

        # 'mask' runs only the scan: a perception without a segmenter ('exg' loads none).
        return PerceptionConfig(detector='unet' if self.detector == 'unet' else 'exg',
                                model=self.model or None, backend=self.backend,
                                threads=self.threads, scan=self.scan_params(),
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
        from croprow_ros1.perception.pipeline import RowPerception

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

    def process(self, msg, want_overlay: bool = True):
        """Return (RowDetection, overlay or None); raises ValueError on an unusable message.

        The detection's ``eor_filtered``/``eor_detected`` come from the end-of-row filter; the
        overlay is 512 x 512 bgr8 (croprow_ros1.perception.overlay.draw_overlay)."""
        from croprow_ros1.perception.scan import prepare_mask

        if self.params.detector == 'mask':
            mask = prepare_mask(to_mask(msg))
            base = None
            with self._lock:
                det = self.perception.process_mask(mask)
        else:
            base = to_bgr8(msg)
            with self._lock:
                mask, det = self.perception.process(base)
        overlay = None
        if want_overlay:
            if base is None:
                base = np.zeros((SCAN_SIZE, SCAN_SIZE, 3), np.uint8)
            overlay = draw_overlay(base, mask, det, self._scan_params)
        return det, overlay


class RowDetectorNode:
    """The rospy driver: parameters, subscriber, publishers, ~reset service."""

    def __init__(self):
        import rospy
        from sensor_msgs.msg import Image
        from std_srvs.srv import Empty

        from croprow_ros1.msg import CropRow

        self._rospy = rospy
        self.params = _params.load(RowDetectorParams, rospy, 'row_detector')
        self.core = RowDetector(self.params)  # loads the model (unet) before subscribing
        self.row_pub = rospy.Publisher('crop_row', CropRow, queue_size=10)
        self.overlay_pub = rospy.Publisher('overlay', Image, queue_size=2)
        self.reset_srv = rospy.Service('~reset', Empty, self.on_reset)
        topic = self.params.input_topic
        self.sub = rospy.Subscriber(topic, Image, self.callback, queue_size=self.params.queue_size,
                                    buff_size=2 ** 24)
        from croprow_ros1.perception.pipeline import model_description

        rospy.loginfo('row_detector: detector=%s (%s), input %s', self.params.detector,
                      model_description(self.core.perception) if self.params.detector != 'mask'
                      else 'triangle scan', rospy.resolve_name(topic))

    def on_reset(self, _req):
        from std_srvs.srv import EmptyResponse

        self.core.reset()
        self._rospy.loginfo('row_detector: end-of-row filter and row track reset')
        return EmptyResponse()

    def callback(self, msg):
        rospy = self._rospy
        want_overlay = self.params.publish_overlay and self.overlay_pub.get_num_connections() > 0
        try:
            det, overlay = self.core.process(msg, want_overlay)
        except Exception as exc:  # a bad frame must not kill the node: invalid row instead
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
    _params.run_node('row_detector', RowDetectorNode, argv)


__all__ = ['RowDetector', 'RowDetectorNode', 'RowDetectorParams', 'draw_overlay', 'main']
