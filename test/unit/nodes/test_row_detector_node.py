"""ROS-free parts of row_detector_node: parameter validation and message processing."""

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from node_helpers import tiny_onnx_model

from croprow_ros1.nodes.ros_image import numpy_to_image
from croprow_ros1.nodes.row_detector import (
    RowDetector,
    RowDetectorParams,
    draw_overlay,
)
from croprow_ros1.perception.pipeline import PerceptionConfig, RowPerception

FIXTURES = Path(__file__).resolve().parents[2] / 'fixtures' / 'crdld'


@pytest.fixture(scope='module')
def tiny_model(tmp_path_factory):
    return tiny_onnx_model(tmp_path_factory.mktemp('tiny_det'))


@pytest.mark.parametrize('values, match', [
    ({'detector': 'unet-but-typo'}, '~detector must be one of'),
    ({'backend': 'tensorrt'}, '~backend must be one of'),
    ({'threads': 0}, r'~threads must be finite and in \[1, 64\]'),
    ({'threads': 65}, '~threads '),
    ({'model': None}, '~model must be a string'),
    ({'queue_size': 0}, '~queue_size '),
    ({'queue_size': 1.5}, '~queue_size must be an integer'),
    ({'publish_overlay': 'yes'}, '~publish_overlay must be a bool'),
    ({'warn_period': 0}, '~warn_period '),
    ({'anchor_threshold': 'high'}, '~anchor_threshold must be a number'),
    ({'anchor_threshold': -1.0}, '~anchor_threshold '),
    ({'roi_scale': 0.5}, '~roi_scale '),
    ({'max_shifts': 3}, '~max_shifts '),
    ({'eor_method': 'median'}, '~eor_method must be one of'),
    ({'anchor_peaks': 0}, '~anchor_peaks '),
    ({'refine_px': -1.0}, '~refine_px '),
    ({'eor_alpha': 1.0}, r'~eor_alpha must be finite and in \[0, 1\)'),
    ({'eor_band_start': 0.7, 'eor_band_end': 0.6}, '~eor_band_end must be > band_start'),
    ({'eor_reset_after': 0}, '~eor_reset_after '),
])
def test_bad_parameters_fail_fast(values, match):
    with pytest.raises(ValueError, match='^' + match):
        RowDetectorParams.from_dict(values)


def test_from_dict_converts_ints_to_floats():
    p = RowDetectorParams.from_dict({'anchor_threshold': 30, 'detector': 'mask'})
    assert p.anchor_threshold == 30.0 and isinstance(p.anchor_threshold, float)


def test_exg_on_fixture_image():
    bgr = cv2.imread(str(FIXTURES / 'image' / '0.jpg'))
    det, overlay = RowDetector(RowDetectorParams()).process(numpy_to_image(bgr, 'bgr8'))
    assert det.valid and (det.width, det.height) == (512, 512)
    assert math.isfinite(det.heading_error_rad) and math.isfinite(det.lateral_offset_px)
    assert overlay.shape == bgr.shape and overlay.dtype == np.uint8
    assert not np.array_equal(overlay, bgr)  # something was drawn


def test_exg_accepts_rgb8():
    bgr = cv2.imread(str(FIXTURES / 'image' / '0.jpg'))
    core = RowDetector(RowDetectorParams())
    a, _ = core.process(numpy_to_image(bgr, 'bgr8'), want_overlay=False)
    b, _ = RowDetector(RowDetectorParams()).process(
        numpy_to_image(np.ascontiguousarray(bgr[:, :, ::-1]), 'rgb8'), want_overlay=False)
    assert a.heading_error_rad == pytest.approx(b.heading_error_rad)
    assert a.lateral_offset_px == pytest.approx(b.lateral_offset_px)


def test_mask_detector_on_label():
    label = cv2.imread(str(FIXTURES / 'label' / '0.jpg'), cv2.IMREAD_GRAYSCALE)
    det, overlay = RowDetector(RowDetectorParams(detector='mask')).process(
        numpy_to_image(label, 'mono8'))
    assert det.valid and abs(det.heading_error_deg) < 20
    assert overlay.shape == (512, 512, 3) and overlay.any()


def test_mask_detector_rejects_colour_image():
    core = RowDetector(RowDetectorParams(detector='mask'))
    with pytest.raises(ValueError, match='single-channel'):
        core.process(numpy_to_image(np.zeros((8, 8, 3), np.uint8), 'bgr8'))


def test_draw_overlay_on_invalid_detection():
    from croprow_ros1.perception.detection import RowDetection

    img = np.zeros((480, 640, 3), np.uint8)
    out = draw_overlay(img, None, RowDetection.invalid(shifts=3))
    assert out.shape == (512, 512, 3) and not np.shares_memory(out, img)


def test_unet_detector_is_the_library_perception_on_the_shipped_model():
    """The node's 'unet' path (shipped model, in-process) gives the library's rows: the same
    numbers as RowPerception on the same frames, every frame valid, plus the EOR filter."""
    core = RowDetector(RowDetectorParams(detector='unet', threads=1))
    assert params_input_topic('unet') == 'image'
    library = RowPerception(PerceptionConfig(detector='unet', threads=1))
    for path in sorted((FIXTURES / 'image').glob('*.jpg')):
        bgr = cv2.imread(str(path))
        det, overlay = core.process(numpy_to_image(bgr, 'bgr8'))
        _, ref = library.process(bgr)  # the same stateful path: EOR filter and row tracking
        assert det.valid and ref.valid, path.name
        assert (det.heading_error_rad, det.bottom_x, det.anchor_x) == pytest.approx(
            (ref.heading_error_rad, ref.bottom_x, ref.anchor_x), abs=1e-9), path.name
        assert overlay.shape == (512, 512, 3) and overlay.dtype == np.uint8
        assert det.eor_detected is False and det.shifts == 0  # mid-row frames


def params_input_topic(detector):
    return RowDetectorParams(detector=detector).input_topic


def test_unet_detector_missing_model_fails_fast(tmp_path):
    with pytest.raises(FileNotFoundError, match=r'missing\.onnx'):
        RowDetector(RowDetectorParams(detector='unet', model=str(tmp_path / 'missing.onnx')))


def test_mask_mode_filters_end_of_row_and_reset_clears_it():
    # rows ending at y = 150 in the image: the anchor band [0, 102) is empty -> n >= 1
    mask = np.zeros((512, 512), np.uint8)
    for x in (180, 256, 332):
        cv2.line(mask, (x, 150), (x + (x - 256) // 2, 511), 255, 6)
    core = RowDetector(RowDetectorParams(detector='mask'))
    msg = numpy_to_image(mask, 'mono8')
    dets = [core.process(msg, want_overlay=False)[0] for _ in range(3)]
    assert all(d.shifts >= 1 for d in dets)
    assert all(math.isfinite(d.eor_filtered) for d in dets)
    assert core.eor.value == pytest.approx(dets[-1].eor_filtered)
    core.reset()
    assert math.isnan(core.eor.value)


def test_mask_mode_accepts_probability_masks():
    label = cv2.imread(str(FIXTURES / 'label' / '0.jpg'), cv2.IMREAD_GRAYSCALE)
    a, _ = RowDetector(RowDetectorParams(detector='mask')).process(
        numpy_to_image(label, 'mono8'), want_overlay=False)
    b, _ = RowDetector(RowDetectorParams(detector='mask')).process(
        numpy_to_image(label.astype(np.float32) / 255.0, '32FC1'), want_overlay=False)
    assert a.valid and b.valid and a.bottom_x == pytest.approx(b.bottom_x, abs=2)


def test_empty_mask_gives_invalid_row_not_nan():
    det, overlay = RowDetector(RowDetectorParams(detector='mask')).process(
        numpy_to_image(np.zeros((64, 64), np.uint8), 'mono8'))
    assert not det.valid and overlay.shape == (512, 512, 3)


def test_faint_mono8_mask_is_not_read_at_full_strength():
    """segmentation_node publishes mono8 = probability x 255: a nearly empty prediction (maximum
    1, probability 0.004) must stay nearly empty, not become a 0/1 mask at full strength."""
    label = cv2.imread(str(FIXTURES / 'label' / '0.jpg'), cv2.IMREAD_GRAYSCALE)
    strong, _ = RowDetector(RowDetectorParams(detector='mask')).process(
        numpy_to_image(label, 'mono8'), want_overlay=False)
    assert strong.valid
    faint = (label > 127).astype(np.uint8)   # the same rows at probability 1/255
    det, _ = RowDetector(RowDetectorParams(detector='mask')).process(
        numpy_to_image(faint, 'mono8'), want_overlay=False)
    assert not det.valid
