"""ROS-free parts of row_detector_node: parameter validation and message processing."""

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('sensor_msgs.msg')
import cv2

from croprow_ros1.nodes.row_detector import (
    RowDetector,
    RowDetectorParams,
    draw_overlay,
)
from croprow_ros1.ros_image import numpy_to_image

FIXTURES = Path(__file__).resolve().parents[1] / 'fixtures' / 'crdld'


def test_defaults_are_valid():
    p = RowDetectorParams()
    assert p.detector == 'exg' and p.queue_size == 1


@pytest.mark.parametrize('values, match', [
    ({'detector': 'unet-but-typo'}, 'detector'),
    ({'queue_size': 0}, 'queue_size'),
    ({'queue_size': 1.5}, 'integer'),
    ({'publish_overlay': 'yes'}, 'bool'),
    ({'warn_period': 0}, 'warn_period'),
    ({'anchor_threshold': 'high'}, 'number'),
    ({'roi_scale': 0.5}, 'roi_scale'),
    ({'max_shifts': 3}, 'max_shifts'),
    ({'eor_alpha': 1.0}, 'alpha'),
    ({'eor_band_start': 0.7, 'eor_band_end': 0.6}, 'band'),
])
def test_bad_parameters_fail_fast(values, match):
    with pytest.raises(ValueError, match=match):
        RowDetectorParams.from_dict(values)


def test_from_dict_converts_ints_to_floats():
    p = RowDetectorParams.from_dict({'anchor_threshold': 30, 'detector': 'mask'})
    assert p.anchor_threshold == 30.0 and isinstance(p.anchor_threshold, float)


def test_exg_on_fixture_image():
    bgr = cv2.imread(str(FIXTURES / 'image' / '0.jpg'))
    det, overlay = RowDetector(RowDetectorParams()).process(numpy_to_image(bgr, 'bgr8'))
    assert det.valid and (det.width, det.height) == (512, 512)
    assert math.isfinite(det.theta_rad) and math.isfinite(det.offset_px)
    assert overlay.shape == bgr.shape and overlay.dtype == np.uint8
    assert not np.array_equal(overlay, bgr)  # something was drawn


def test_exg_accepts_rgb8():
    bgr = cv2.imread(str(FIXTURES / 'image' / '0.jpg'))
    core = RowDetector(RowDetectorParams())
    a, _ = core.process(numpy_to_image(bgr, 'bgr8'), want_overlay=False)
    b, _ = RowDetector(RowDetectorParams()).process(
        numpy_to_image(np.ascontiguousarray(bgr[:, :, ::-1]), 'rgb8'), want_overlay=False)
    assert a.theta_rad == pytest.approx(b.theta_rad) and a.offset_px == pytest.approx(b.offset_px)


def test_mask_detector_on_label():
    label = cv2.imread(str(FIXTURES / 'label' / '0.jpg'), cv2.IMREAD_GRAYSCALE)
    det, overlay = RowDetector(RowDetectorParams(detector='mask')).process(
        numpy_to_image(label, 'mono8'))
    assert det.valid and abs(det.theta_deg) < 20
    assert overlay.shape == (*label.shape, 3)


def test_mask_detector_rejects_colour_image():
    core = RowDetector(RowDetectorParams(detector='mask'))
    with pytest.raises(ValueError, match='single-channel'):
        core.process(numpy_to_image(np.zeros((8, 8, 3), np.uint8), 'bgr8'))


def test_draw_overlay_on_invalid_detection():
    from croprow_ros1.detection import RowDetection

    img = np.zeros((480, 640, 3), np.uint8)
    out = draw_overlay(img, RowDetection.invalid(shifts=3))
    assert out.shape == img.shape and not np.shares_memory(out, img)
