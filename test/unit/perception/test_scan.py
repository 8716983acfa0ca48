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
    assert abs(det.heading_error_deg - true_theta) <= 1.0
    assert abs(det.lateral_offset_px - (bottom_c - H / 2)) <= 2.0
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
    # the paper's scan is off by the anchor's column quantisation (0.34 deg here) ...
    assert abs(plain.heading_error_deg - truth) > 0.2
    # ... the refit to the mask pixels recovers the drawn row (top x 270, bottom x 300)
    assert abs(refined.heading_error_deg - truth) < 0.05
    assert abs(refined.anchor_x - 270) < 0.2 and abs(refined.bottom_x - 300) < 0.2


def test_probability_and_binary_masks_agree():
    m = draw_rows(240, 236, 180, -200)
    blurred = cv2.GaussianBlur(m.astype(np.float32), (0, 0), 2.0)
    a, b = triangle_scan(m), triangle_scan(blurred / blurred.max())
    assert abs(a.bottom_x - b.bottom_x) <= 2 and abs(a.heading_error_deg - b.heading_error_deg) <= 0.5


def test_resizes_any_mask_size():
    m = draw_rows(256, 256, 190, -250)
    small = cv2.resize(m * 255, (256, 256), interpolation=cv2.INTER_NEAREST)
    det = triangle_scan(small)
    assert det.valid and abs(det.lateral_offset_px) <= 3 and (det.width, det.height) == (512, 512)


@pytest.mark.parametrize("mask", [np.zeros((512, 512)), np.ones((512, 512)),
                                  np.full((512, 512), np.nan), np.full((300, 200), 255, np.uint8),
                                  np.zeros((64, 64), bool)])
def test_degenerate_masks_give_invalid_rows(mask):
    det = triangle_scan(mask)
    assert not det.valid
    assert math.isnan(det.heading_error_rad) and math.isnan(det.lateral_offset_px)


def test_nan_and_inf_pixels_are_ignored():
    m = draw_rows(256, 250, 190, -250).astype(np.float32)
    m[100:110, :] = np.nan
    m[300:302, :50] = -np.inf
    det = triangle_scan(m)
    assert det.valid and abs(det.lateral_offset_px) <= 2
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


def test_eor_filter_forgets_after_exactly_reset_after_quiet_frames():
    f = EndOfRowFilter(EorParams(reset_after=3))
    f.update(_eor_det(200.0))
    for k in range(2):
        assert f.update(RowDetection(valid=True, shifts=0)).eor_filtered == 200.0, k
    assert math.isnan(f.update(RowDetection(valid=True, shifts=0)).eor_filtered)
    f.update(_eor_det(200.0))                  # a shifted frame restarts the count
    f.update(RowDetection(valid=True, shifts=0))
    f.update(_eor_det(210.0))
    f.update(RowDetection(valid=True, shifts=0))
    f.update(RowDetection(valid=True, shifts=0))
    assert f.value == pytest.approx(0.8 * 200 + 0.2 * 210)


def test_eor_filter_ignores_unshifted_or_nan_rows():
    f = EndOfRowFilter()
    f.update(_eor_det(200.0))
    f.update(_eor_det(300.0, shifts=0))        # n = 0: no end of row in view, even with a value
    f.update(_eor_det(math.nan, shifts=2))     # shifted but no EOR value
    assert f.value == 200.0


@pytest.mark.parametrize("value, inside", [(204.8, True), (307.2, True), (204.7, False),
                                           (307.3, False)])
def test_eor_band_bounds_are_inclusive(value, inside):
    f = EndOfRowFilter(EorParams(alpha=0.0))   # alpha 0: the filtered value is the new one
    assert f.update(_eor_det(value)).eor_detected is inside
    assert f.band == pytest.approx((204.8, 307.2))


@pytest.mark.parametrize("mask, scale", [
    (np.eye(512, dtype=np.uint8), 1.0),                  # 0/1 mask as it is
    (np.eye(512, dtype=np.uint8) * 2, 2 / 255),          # 0-255 mask (peak 2)
    (np.eye(512, dtype=np.uint8) * 255, 1.0),
    (np.eye(512, dtype=np.uint16) * 256, 256 / 65535),   # 16-bit mask
    (np.eye(512, dtype=np.float32) * 0.4, 0.4),          # probabilities as they are
    (np.eye(512, dtype=np.float32) * 200, 200 / 255),    # float 0-255
    (np.eye(512, dtype=np.float32) * 1000, 1000 / 65535),
])
def test_prepare_mask_scales_by_type_and_peak(mask, scale):
    m = prepare_mask(mask)
    assert m.dtype == np.float32 and m.shape == (512, 512) and m.flags.c_contiguous
    assert m[10, 10] == pytest.approx(scale, rel=1e-6) and m[10, 11] == 0.0


def test_prepare_mask_channels_infinities_and_resize():
    rgb = np.zeros((512, 512, 3), np.uint8)
    rgb[5, 5] = (255, 0, 0)
    assert prepare_mask(rgb)[5, 5] == pytest.approx(1 / 3)
    f = np.zeros((512, 512), np.float32)
    f[1, 1], f[2, 2] = np.inf, -np.inf
    m = prepare_mask(f)
    assert (m[1, 1], m[2, 2]) == (1.0, 0.0)
    small = np.zeros((256, 256), np.uint8)
    small[10, 10] = 1                                     # nearest: a pixel stays 0/1
    up = prepare_mask(small)
    assert set(np.unique(up)) == {0.0, 1.0} and up[20:22, 20:22].all()


def test_fallback_anchor_halves_the_confidence():
    """Same row, anchor found vs anchor guessed (fallback at the same column): half the
    confidence (FALLBACK_CONFIDENCE_FACTOR), the same line."""
    m = np.zeros((512, 512), np.float32)
    m[:, 254:259] = 1.0                                   # a vertical row at x = 256, 5 px wide
    m[:, 254:259] *= np.linspace(0.2, 0.25, 512)[:, None]  # faint: confidence below 1
    # contrast-only confidence (full_support=0); the paper's scoring keeps the fallback row valid;
    # mask_level 0: the faint mask's own values are the row pixels
    found = triangle_scan(m, ScanParams(anchor_threshold=10.0, full_support=0, mask_level=0))
    guessed = triangle_scan(m, ScanParams(anchor_threshold=1e6, fallback_anchor=256.0, full_support=0,
                                          fallback_valid=True, mask_level=0))
    assert found.shifts == 0 and guessed.shifts == SHIFTS_ALL_FAILED
    assert 0.2 < found.confidence < 1.0
    assert guessed.confidence == pytest.approx(0.5 * found.confidence)
    assert guessed.bottom_x == found.bottom_x == 256.0


def test_confidence_is_the_line_contrast_over_a_quarter_height():
    """confidence = (best line sum - median candidate sum) / (H / 4), clipped to [0, 1]."""
    for level in (0.1, 0.2, 0.4):
        m = np.zeros((512, 512), np.float32)
        m[:, 256] = level                                 # 1 px row: candidates off it see ~0
        det = triangle_scan(m, ScanParams(anchor_threshold=5.0, full_support=0, mask_level=0))
        assert det.line_score == pytest.approx(512 * level, rel=1e-5)
        assert det.confidence == pytest.approx(min(1.0, (512 * level - 0) / 128), abs=0.03)


def test_multi_peak_anchor_keeps_the_strong_line_nearest_the_centre():
    """anchor_peaks > 1: among the strong lines of the k anchor peaks, the one whose bottom point
    is nearest W/2 (the paper's argmax takes the strongest column)."""
    m = np.zeros((512, 512), np.float32)
    m[:, 300:304] = 1.0          # strongest, off centre
    m[:, 250:253] = 0.9          # weaker, but central
    # mask_level 0: the column sums of the mask values (both lines are row pixels at 0.5)
    paper = triangle_scan(m, ScanParams(anchor_threshold=10.0, mask_level=0))
    multi = triangle_scan(m, ScanParams(anchor_threshold=10.0, anchor_peaks=2, mask_level=0))
    assert paper.anchor_x == pytest.approx(301.5) and paper.bottom_x == pytest.approx(301.5)
    assert multi.anchor_x == pytest.approx(251.0) and multi.bottom_x == pytest.approx(251.0)
    # a much weaker central line (line sum < peak_score_ratio of the best) is not chosen
    m[:, 250:253] = 0.3
    weak = triangle_scan(m, ScanParams(anchor_threshold=10.0, anchor_peaks=2, mask_level=0))
    assert weak.anchor_x == pytest.approx(301.5)


def test_anchor_is_no_neighbours_flank_at_the_band_border():
    """A neighbour row centred just left of the anchor columns (x0 = 0.2 W = 102) reaches into
    them with its blurred flank, stronger there than the central row's peak: the flank rises
    towards the border, so it is no anchor, and the central row is found (with mask_level). The
    paper's column sums (mask_level 0) take the border column, whose triangle holds a single
    candidate: no row at all."""
    m = np.zeros((512, 512), np.float32)
    m[:, 86:110] = 1.0             # the neighbour: its centre (98) lies outside the anchor columns
    m[:, 254:258] = 0.8            # the central row, weaker
    m = cv2.GaussianBlur(m, (0, 0), 2.0)
    assert m[:, 102].sum() > m[:, 256].sum()  # the flank at the border beats the central peak
    det = triangle_scan(m, ScanParams(anchor_threshold=10.0))
    assert det.valid and det.anchor_x == pytest.approx(255.5, abs=1.0)
    assert det.bottom_x == pytest.approx(255.5, abs=1.5)
    paper = triangle_scan(m, ScanParams(anchor_threshold=10.0, mask_level=0))
    assert not paper.valid and paper.shifts == 0
    # a profile that only rises towards a border holds no anchor at all
    flank = np.zeros((512, 512), np.float32)
    flank[:, 86:110] = 1.0
    flank = cv2.GaussianBlur(flank, (0, 0), 2.0)
    assert triangle_scan(flank, ScanParams(anchor_threshold=10.0, fallback_anchor=None)).shifts == \
        SHIFTS_ALL_FAILED


def test_wide_search_keeps_a_weak_central_row_over_a_strong_neighbour():
    """A weak central row (patchy: line contrast < 0.5, so the wide search runs) between two
    strong full-height neighbours whose bottoms lie far off W/2 (CRDLD v1 val 232.jpg): the scan's
    own row is the central one (its bottom is nearer W/2), so it stays; the wide search replaced
    it by the neighbour at confidence 1 (a wrong row scored as good)."""
    m = np.zeros((512, 512), np.float32)
    for y, n in [(0, 50), (150, 10), (300, 10), (450, 10)]:  # the central row 290 -> 300
        cv2.line(m, (round(290 + 10 * y / 511), y), (round(290 + 10 * (y + n) / 511), y + n),
                 1.0, 5)
    cv2.line(m, (250, 0), (70, 511), 1.0, 5)
    cv2.line(m, (330, 0), (510, 511), 1.0, 5)
    contrast = triangle_scan(m, ScanParams(full_support=0))
    assert contrast.valid and 0.02 < contrast.confidence < 0.5
    det = triangle_scan(m, ScanParams(refine_px=4.0, wide_search=True))
    assert det.valid and det.bottom_x == pytest.approx(300.0, abs=2.0)
    assert det.anchor_x == pytest.approx(290.0, abs=2.0) and det.confidence < 0.5
    # without the central row the wide search's row is the nearest to W/2 that there is
    m2 = np.zeros((512, 512), np.float32)
    cv2.line(m2, (250, 0), (70, 511), 1.0, 5)
    cv2.line(m2, (330, 0), (510, 511), 1.0, 5)
    wide = triangle_scan(m2, ScanParams(refine_px=4.0, wide_search=True))
    assert wide.valid and wide.bottom_x == pytest.approx(70.0, abs=3.0)
