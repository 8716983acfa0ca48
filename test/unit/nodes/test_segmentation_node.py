"""ROS-free parts of segmentation_node: parameters, image -> mono8 mask, bad input."""

import numpy as np
import pytest

pytest.importorskip('sensor_msgs.msg')
import cv2
from node_helpers import FIXTURES, tiny_onnx_model

from croprow_ros1.nodes.ros_image import image_to_numpy, numpy_to_image
from croprow_ros1.nodes.segmentation import (
    Segmentation,
    SegmentationParams,
    probability_to_mono8,
)


@pytest.fixture(scope='module')
def tiny_model(tmp_path_factory):
    return tiny_onnx_model(tmp_path_factory.mktemp('tiny_seg'))


@pytest.mark.parametrize('values, match', [
    ({'backend': 'tensorrt'}, 'backend'),
    ({'threads': 0}, 'threads'),
    ({'threads': 2.0}, 'integer'),
    ({'queue_size': 0}, 'queue_size'),
    ({'model': 3}, 'string'),
    ({'warn_period': -1.0}, 'warn_period'),
])
def test_bad_parameters_fail_fast(values, match):
    with pytest.raises(ValueError, match=match):
        SegmentationParams.from_dict(values)


def test_missing_model_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match=r'none\.onnx'):
        Segmentation(SegmentationParams(model=str(tmp_path / 'none.onnx')))


def test_probability_to_mono8():
    p = np.array([[0.0, 0.5], [1.0, np.nan]], np.float32)
    out = probability_to_mono8(cv2.resize(p, (512, 512), interpolation=cv2.INTER_NEAREST))
    assert out.shape == (512, 512) and out.dtype == np.uint8
    assert out[0, 0] == 0 and out[0, 511] == 128 and out[511, 0] == 255 and out[511, 511] == 0
    small = probability_to_mono8(np.full((64, 64), 2.0, np.float32))  # resized and clipped
    assert small.shape == (512, 512) and small.min() == 255


class FakeSegmenter:
    def __init__(self):
        self.seen = []

    def __call__(self, bgr):
        self.seen.append(bgr)
        return np.full((512, 512), 0.25, np.float32)


@pytest.mark.parametrize('encoding', ['bgr8', 'rgb8', 'bgra8', 'rgba8', 'mono8'])
def test_every_colour_encoding_reaches_the_network_as_bgr(encoding):
    bgr = np.zeros((4, 6, 3), np.uint8)
    bgr[..., 0], bgr[..., 1], bgr[..., 2] = 10, 20, 30
    arr = {'bgr8': bgr, 'rgb8': bgr[..., ::-1],
           'bgra8': np.dstack([bgr, np.full((4, 6), 255, np.uint8)]),
           'rgba8': np.dstack([bgr[..., ::-1], np.full((4, 6), 255, np.uint8)]),
           'mono8': bgr[..., 1]}[encoding]
    fake = FakeSegmenter()
    mask = Segmentation(SegmentationParams(), segmenter=fake).process(
        numpy_to_image(np.ascontiguousarray(arr), encoding))
    seen = fake.seen[0]
    assert seen.shape == (4, 6, 3)
    expected = (20, 20, 20) if encoding == 'mono8' else (10, 20, 30)
    assert tuple(seen[0, 0]) == expected
    assert mask.shape == (512, 512) and mask.dtype == np.uint8 and mask[0, 0] == 64


def test_bad_message_raises_value_error():
    core = Segmentation(SegmentationParams(), segmenter=FakeSegmenter())
    msg = numpy_to_image(np.zeros((8, 8, 3), np.uint8), 'bgr8')
    msg.data = msg.data[:10]
    with pytest.raises(ValueError, match='image data'):
        core.process(msg)
    msg = numpy_to_image(np.zeros((8, 8, 3), np.uint8), 'bgr8')
    msg.encoding = 'yuv422'
    with pytest.raises(ValueError, match='unsupported'):
        core.process(msg)


def test_real_onnx_model_on_fixture(tiny_model):
    core = Segmentation(SegmentationParams(model=str(tiny_model), threads=1))
    bgr = cv2.imread(str(FIXTURES / 'image' / '0.jpg'))
    mask = core.process(numpy_to_image(bgr, 'bgr8'))
    assert mask.shape == (512, 512) and mask.dtype == np.uint8
    out = numpy_to_image(mask, 'mono8')
    assert out.encoding == 'mono8' and (out.width, out.height, out.step) == (512, 512, 512)
    np.testing.assert_array_equal(image_to_numpy(out), mask)
