"""Triangle scan and end-of-row scan on synthetic masks with known rows, and on bad input."""

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from croprow_ros1.evaluation.synthetic import draw_rows
from croprow_ros1.perception.detection import RowDetection
from croprow_ros1.perception.eor import EndOfRowFilter, EorParams
from croprow_ros1.perception.scan import SHIFTS_ALL_FAILED, ScanParams, prepare_mask, triangle_scan

H = 512


@settings(max_examples=60, deadline=None)
@given(bottom_c=st.floats(210, 300), tilt=st.floats(-25, 25), spacing=st.floats(150, 230),
       vp_y=st.floats(-400, -120))
def test_scan_recovers_central_row(bottom_c, tilt, spacing, vp_y):
    """Bottom points inside the triangle ROI [0.4H, 0.9H] (the paper's design range)."""
    m = draw_rows(bottom_c, bottom_c - tilt, spacing, vp_y)
    det = triangle_scan(m)
    true_theta = math.degrees(math.atan2(tilt, H - 1))
    assert det.valid and det.shifts == 0
    assert abs(det.theta_deg - true_theta) <= 1.0
    assert abs(det.offset_px - (bottom_c - H / 2)) <= 2.0
    assert det.bottom_y == H - 1 and det.anchor_y == 0
    assert 0.0 < det.confidence <= 1.0


@pytest.mark.parametrize("y_end,shifts,band", [(80, 1, (0, 102)), (150, 1, (0, 102)),
                                               (180, 2, (102, 204)), (250, 2, (102, 204)),
                                               (285, SHIFTS_ALL_FAILED, (204, 306))])
def test_shifted_roi_and_end_of_row(y_end, shifts, band):
    m = draw_rows(256, 250, 190, -250, y_end=y_end)
    det = triangle_scan(m, ScanParams(eor_method="edge", fallback_valid=True))
    assert det.shifts == shifts
    assert det.valid
    if band[0] <= y_end < band[1]:
        assert abs(det.eor_raw - y_end) <= 4
    assert band[0] <= det.eor_raw <= band[1]


def test_paper_argmax_eor_stays_in_band():
    m = draw_rows(256, 250, 190, -250, y_end=120)
    det = triangle_scan(m, ScanParams(eor_method="argmax"))
    assert det.shifts == 1 and 0 <= det.eor_raw <= 102


def test_fallback_row_is_never_valid_unless_scoring_like_the_paper():
    m = draw_rows(256, 250, 190, -250, y_end=330)  # every anchor band is empty
    robot = triangle_scan(m)
    assert robot.shifts == SHIFTS_ALL_FAILED and not robot.valid
    assert math.isfinite(robot.eor_raw)  # the end of row is still reported
    paper = triangle_scan(m, ScanParams(fallback_valid=True))
    assert paper.shifts == SHIFTS_ALL_FAILED and paper.valid


def test_all_bands_empty_without_fallback_is_invalid():
    m = draw_rows(256, 250, 190, -250, y_end=330)
    det = triangle_scan(m, ScanParams(fallback_anchor=None))
    assert not det.valid and det.shifts == SHIFTS_ALL_FAILED


def test_refine_is_closer_on_tilted_rows():
    m = draw_rows(300, 270, 190, -250)
    truth = math.degrees(math.atan2(30, H - 1))
    plain = triangle_scan(m)
    refined = triangle_scan(m, ScanParams(refine_px=6))
    assert abs(refined.theta_deg - truth) <= abs(plain.theta_deg - truth) + 1e-6
    assert abs(refined.bottom_x - 300) <= 1.0


def test_probability_and_binary_masks_agree():
    m = draw_rows(240, 236, 180, -200)
    blurred = cv2.GaussianBlur(m.astype(np.float32), (0, 0), 2.0)
    a, b = triangle_scan(m), triangle_scan(blurred / blurred.max())
    assert abs(a.bottom_x - b.bottom_x) <= 2 and abs(a.theta_deg - b.theta_deg) <= 0.5


def test_resizes_any_mask_size():
    m = draw_rows(256, 256, 190, -250)
    small = cv2.resize(m * 255, (256, 256), interpolation=cv2.INTER_NEAREST)
    det = triangle_scan(small)
    assert det.valid and abs(det.offset_px) <= 3 and (det.width, det.height) == (512, 512)


@pytest.mark.parametrize("mask", [np.zeros((512, 512)), np.ones((512, 512)),
                                  np.full((512, 512), np.nan), np.full((300, 200), 255, np.uint8),
                                  np.zeros((64, 64), bool)])
def test_degenerate_masks_give_invalid_rows(mask):
    det = triangle_scan(mask)
    assert not det.valid
    assert math.isnan(det.theta_rad) and math.isnan(det.offset_px)


def test_nan_and_inf_pixels_are_ignored():
    m = draw_rows(256, 250, 190, -250).astype(np.float32)
    m[100:110, :] = np.nan
    m[300:302, :50] = -np.inf
    det = triangle_scan(m)
    assert det.valid and abs(det.offset_px) <= 2
    assert np.isfinite(prepare_mask(m)).all()


def test_non_binary_uint8_mask_is_scaled():
    m = draw_rows(256, 250, 190, -250) * 200
    assert prepare_mask(m).max() == pytest.approx(200 / 255)
    assert triangle_scan(m).valid


@pytest.mark.parametrize("bad", [np.zeros((0, 0)), np.zeros((4, 4, 4, 4)), np.zeros(10)])
def test_unusable_arrays_raise(bad):
    with pytest.raises(ValueError):
        triangle_scan(bad)


def test_bad_parameters_fail_fast():
    with pytest.raises(ValueError):
        ScanParams(roi_scale=0.5)
    with pytest.raises(ValueError):
        ScanParams(max_shifts=3)
    with pytest.raises(ValueError):
        ScanParams(eor_method="mean")


def _eor_det(raw, shifts=1):
    return RowDetection(valid=True, shifts=shifts, eor_raw=raw)


def test_eor_filter_converges_geometrically():
    f = EndOfRowFilter(EorParams(alpha=0.8))
    f.update(_eor_det(100.0))
    for k in range(1, 40):
        v = f.update(_eor_det(250.0)).eor_filtered
        assert v == pytest.approx(250 - 150 * 0.8 ** k)
    assert f.value == pytest.approx(250, abs=0.2)


def test_eor_trigger_band_and_reset():
    f = EndOfRowFilter()
    assert not f.update(_eor_det(150.0)).eor_detected
    for _ in range(25):
        det = f.update(_eor_det(260.0, shifts=SHIFTS_ALL_FAILED))
    assert det.eor_detected and 204.8 <= det.eor_filtered <= 307.2
    for _ in range(5):
        det = f.update(RowDetection(valid=True, shifts=0))
    assert not det.eor_detected and math.isnan(f.value)
    f.update(_eor_det(120.0))
    f.reset()
    assert math.isnan(f.value)


def test_eor_sequence_from_masks():
    """A row end approaching the camera: n goes 0 -> 1 -> 2 -> all failed and the exit triggers."""
    f = EndOfRowFilter()
    seen, triggered_at = [], None
    for y_end in range(0, 320, 8):
        det = f.update(triangle_scan(draw_rows(256, 250, 190, -250, y_end=y_end),
                                     ScanParams(eor_method="edge")))
        seen.append(det.shifts)
        if det.eor_detected and triggered_at is None:
            triggered_at = y_end
    assert seen[0] == 0 and {1, 2, SHIFTS_ALL_FAILED} <= set(seen)
    assert seen == sorted(seen)
    assert triggered_at is not None and 204 <= triggered_at <= 320


def test_confidence_falls_with_the_share_of_rows_the_mask_shows():
    full = draw_rows(256, 250, 190, -250).astype(np.float32)
    broken = full.copy()
    broken[np.arange(512) % 64 >= 16] = 0  # the row is seen on a quarter of the image rows
    c_full = triangle_scan(full, ScanParams(refine_px=4)).confidence
    c_broken = triangle_scan(broken, ScanParams(refine_px=4)).confidence
    c_old = triangle_scan(broken, ScanParams(refine_px=4, full_support=0)).confidence
    assert c_full > 0.9 and c_broken < 0.6 * c_full and c_old > c_broken
