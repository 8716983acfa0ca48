"""Segmentation node: camera image -> crop-row mask (U-Net).

Subscribes ``image`` (sensor_msgs/Image: rgb8, bgr8, bgra8, rgba8, mono8, ...; or
sensor_msgs/CompressedImage JPEG/PNG, ``~image_transport``), publishes
``crop_row_mask`` (sensor_msgs/Image mono8, 512 x 512, probability * 255, the input's header).
The network runs in the library (``croprow_ros1.segmentation.infer.load_segmenter``); this
module only converts messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import rospy
from sensor_msgs.msg import Image

from croprow_ros1 import SCAN_SIZE
from croprow_ros1.nodes import _live, _params
from croprow_ros1.nodes._live import Health, InputStats
from croprow_ros1.nodes.image_input import ImageInput, image_transport_param, input_timeout_param
from croprow_ros1.nodes.ros_image import any_to_bgr8, numpy_to_image
from croprow_ros1.params import derived, param
from croprow_ros1.perception.pipeline import PerceptionConfig
from croprow_ros1.segmentation.infer import load_segmenter


@dataclass(frozen=True)
class SegmentationParams:
    """Private (~) parameters of segmentation_node (ranges, units: the library fields')."""

    model: str = param('', "model file (.onnx for onnx, model.pt for torch) or a folder with "
                           "them; '' = the shipped models/unet16/model_int8.onnx", 'path')
    backend: str = derived(PerceptionConfig, 'backend')
    threads: int = derived(PerceptionConfig, 'threads')
    queue_size: int = _params.queue_size(1)
    warn_period: float = _params.warn_period()
    image_transport: str = image_transport_param()
    input_timeout: float = input_timeout_param('image')

    def __post_init__(self):
        _params.validate(self)

    @classmethod
    def from_dict(cls, values: dict) -> SegmentationParams:
        return _params.from_dict(cls, values)


def probability_to_mono8(prob: np.ndarray) -> np.ndarray:
    """512x512 uint8 image of a probability mask (NaN -> 0, clipped to [0, 1], * 255 rounded)."""
    p = np.nan_to_num(np.asarray(prob, dtype=np.float32), nan=0.0, posinf=1.0, neginf=0.0)
    if p.shape != (SCAN_SIZE, SCAN_SIZE):
        p = cv2.resize(p, (SCAN_SIZE, SCAN_SIZE), interpolation=cv2.INTER_LINEAR)
    return np.rint(np.clip(p, 0.0, 1.0) * 255.0).astype(np.uint8)


class Segmentation:
    """ROS-free core of the node: one sensor_msgs/Image in, a 512x512 mono8 array out."""

    def __init__(self, params: SegmentationParams, segmenter=None):
        self.params = params
        if segmenter is None:
            segmenter = load_segmenter(params.model or None, params.backend, params.threads)
        self.segmenter = segmenter

    def process(self, msg) -> np.ndarray:
        """Raises ValueError on an unusable message."""
        return probability_to_mono8(self.segmenter(any_to_bgr8(msg)))


class SegmentationNode:
    """The rospy driver: parameters, model, subscriber, publisher, /diagnostics."""

    def __init__(self):
        self.params = _params.load(SegmentationParams, 'segmentation')
        self.core = Segmentation(self.params)  # load the model before subscribing
        seg = self.core.segmenter
        self.pub = rospy.Publisher('crop_row_mask', Image, queue_size=2)
        self.inputs = InputStats()
        self.failed = 0
        self.health = Health('segmentation', 'crop_row_mask',
                             self.fill_diagnostics)
        self.input = ImageInput('segmentation', 'image', self.callback,
                                self.params.image_transport, self.params.queue_size,
                                timeout=self.params.input_timeout)
        rospy.loginfo('segmentation: %s model %s (input %s px, %d threads); %s (%s) -> %s',
                      seg.backend, seg.path, seg.input_size, self.params.threads,
                      self.input.topic, self.input.describe(), rospy.resolve_name('crop_row_mask'))

    def callback(self, msg):
        try:
            mask = self.core.process(msg)
        except Exception as exc:  # a bad frame must not kill the node
            rospy.logwarn_throttle(self.params.warn_period,
                                   'segmentation: cannot use image (%s: %s); publishing an '
                                   'empty mask', type(exc).__name__, exc)
            mask = np.zeros((SCAN_SIZE, SCAN_SIZE), np.uint8)
            self.failed += 1
            ok = False
        else:
            ok = True
        self.pub.publish(numpy_to_image(mask, 'mono8', msg.header))
        self.inputs.add(rospy.get_time(), _live.latency(msg.header.stamp), ok)

    def fill_diagnostics(self, stat) -> None:
        seg = self.core.segmenter
        s = self.inputs.summary(rospy.get_time())
        level = _live.input_level('image', s, check_valid=False)
        if level[0] == _live.OK and math.isfinite(s.valid_share) and s.valid_share < 1.0:
            level = (_live.WARN, f'{100 * (1 - s.valid_share):.0f} % of the images unusable')
        _live.fill_input(stat, 'image', s, {
            'backend': seg.backend, 'model': seg.path, 'input size [px]': seg.input_size,
            'threads': self.params.threads, 'unusable images': self.failed,
            'frames': self.inputs.total}, level=level)


def main(argv=None):
    _params.run_node('segmentation', SegmentationNode, argv)


__all__ = ['Segmentation', 'SegmentationNode', 'SegmentationParams', 'main',
           'probability_to_mono8']
