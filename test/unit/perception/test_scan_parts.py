"""The triangle scan's parts against their definitions: the line sums' sampling, the plateau
centre, the anchor peaks, the triangle ROI of Eq. 4, the end-of-row scan's band and methods,
the support term, the refit, the confidence of a given line, and the validity rules at their
bounds (mutation survivors of scan.py)."""

import math

import numpy as np
import pytest

from croprow_ros1.perception import scan as sc
from croprow_ros1.perception.scan import SHIFTS_ALL_FAILED, ScanParams, prepare_mask, triangle_scan

H = 512


def _row(x_top, x_bottom, width=5, y0=0, y1=H, value=1.0, mask=None):
    """A straight row from (x_top, 0) to (x_bottom, H-1), drawn on rows y0..y1-1."""
    m = np.zeros((H, H), np.float32) if mask is None else mask
    for y in range(y0, y1):
        x = x_top + (x_bottom - x_top) * y / (H - 1)
        lo = round(x - (width - 1) / 2)
        m[y, max(0, lo):max(0, lo + width)] = value
    return m


# ---- line sums: one sample per image row, rounded half up ------------------------------------
def test_line_sums_sample_one_pixel_per_row_along_the_segment():
    rng = np.random.default_rng(3)
    m = rng.random((H, H)).astype(np.float32)
    for ax in (-30, 0, 37, 256, 511, 540):   # an anchor beyond the sides: the clipped path
        px = np.array([0, 5, 200, 256, 300, 511], np.int32)
        got = sc._line_sums(m, ax, px)
        for p, g in zip(px, got):
            ys = np.arange(H)
            xs = ax + np.floor((p - ax) * ys / (H - 1) + 0.5).astype(int)   # round half up
            assert g == pytest.approx(float(m[ys, np.clip(xs, 0, H - 1)].sum()), rel=1e-5)


def test_grid_sums_sample_each_summed_row_once_and_count_zero_beyond_the_sides():
    """The wide search's line sums: for each (top, bottom) the mask at round(x(y)) on the summed
    rows, 0 where x(y) lies beyond the image, scaled to the full height."""
    rng = np.random.default_rng(4)
    m = rng.random((H, H)).astype(np.float32)
    tops = np.array([-1600.0, -700.0, -256.0, -3.0, 0.0, 255.5, 511.0, 700.0, 2200.0], np.float32)
    bottoms = np.array([0.0, 17.0, 256.0, 511.0], np.float32)
    rows = np.arange(0, H, 8, dtype=np.int32)
    got = sc._grid_sums(m, tops, bottoms, rows)
    t = (rows / (H - 1)).astype(np.float32)
    for i, top in enumerate(tops):
        for j, bottom in enumerate(bottoms):
            xs = np.rint(top * (1 - t) + bottom * t).astype(int)
            inside = (xs >= 0) & (xs < H)
            want = float(m[rows[inside], xs[inside]].sum()) * H / len(rows)
            assert got[i, j] == pytest.approx(want, rel=1e-5, abs=1e-4)


def test_line_sums_of_a_drawn_line_count_every_row_once():
    m = np.zeros((H, H), np.float32)
    ys = np.arange(H)
    xs = 100 + np.floor((400 - 100) * ys / (H - 1) + 0.5).astype(int)
    m[ys, xs] = 1.0
    sums = sc._line_sums(m, 100, np.array([399, 400, 401], np.int32))
    assert sums[1] == H and sums[0] < H and sums[2] < H


# ---- the plateau centre and the anchor peaks ----------------------------------------------------
def test_plateau_argmax_is_the_first_plateaus_centre():
    v = np.zeros(50)
    v[10:14] = 5.0                              # a plateau 10..13: centre 11.5
    assert sc._plateau_argmax(v) == 11.5
    v[30:33] = 5.0                              # a second, equal plateau: the first one wins
    assert sc._plateau_argmax(v) == 11.5
    v[12] = 5.0 + 1e-9                          # equal within the tolerance: still the plateau
    assert sc._plateau_argmax(v) == 11.5
    v[31] = 5.1                                 # a strict maximum
    assert sc._plateau_argmax(v) == 31.0
    assert sc._plateau_argmax(np.array([2.0])) == 0.0


def test_peaks_are_strongest_first_apart_and_above_the_floor():
    v = np.zeros(200)
    v[20:24] = 9.0          # centre 21.5
    v[60] = 7.0
    v[66] = 8.0             # within min_distance of nothing chosen yet: chosen before 60
    v[150] = 3.0            # below the floor
    got = sc._peaks(v, 3, 10, 4.0)
    assert got == [21.5, 66.0]                  # 60 is within 10 of 66; 150 is below 4
    assert sc._peaks(v, 1, 10, 4.0) == [21.5]
    assert sc._peaks(v, 4, 3, 4.0) == [21.5, 66.0, 60.0]
    assert sc._peaks(v, 3, 10, 9.5) == []


# ---- the triangle ROI (paper Eq. 4) --------------------------------------------------------------
@pytest.mark.parametrize("ax,lo,hi", [
    (150.0, math.ceil(0.4 * H), math.floor(150 + 0.2 * H)),          # A <= 0.6H: B = 0.4H
    (0.6 * H, math.ceil(0.4 * H), math.floor(0.6 * H + 0.2 * H)),
    (320.0, math.ceil(320 - 0.2 * H), math.floor(320 + 0.2 * H)),     # 0.6H < A < 0.7H
    (0.7 * H, math.ceil(0.7 * H - 0.2 * H), math.floor(0.9 * H)),     # A >= 0.7H: C = 0.9H
    (500.0, math.ceil(500 - 0.2 * H), math.floor(0.9 * H)),
])
def testcandidate_range_is_eq_4(ax, lo, hi):
    assert sc.candidate_range(ax) == (lo, hi)


def testcandidate_range_stays_in_the_image_and_non_empty():
    assert sc.candidate_range(0.0) == (205, 205)        # B = 0.4H, C = 0.2H < B: one candidate
    lo, hi = sc.candidate_range(511.0)
    assert lo <= hi <= H - 1


def test_at_range_edge_flags_a_bottom_on_an_inner_edge_of_the_triangle():
    lo, hi = sc.candidate_range(256.0)                   # (205, 358)
    assert sc._at_range_edge(256.0, lo) and sc._at_range_edge(256.0, lo + 1.0)
    assert not sc._at_range_edge(256.0, lo + 1.5)
    assert sc._at_range_edge(256.0, hi) and sc._at_range_edge(256.0, hi - 1.0)
    assert not sc._at_range_edge(256.0, hi - 1.5)
    assert not sc._at_range_edge(256.0, 280.0)


# ---- the end-of-row scan ----------------------------------------------------------------------
@pytest.mark.parametrize("shifts", [1, 2, 3])
def test_eor_scan_reads_the_band_above_the_shifted_anchor_roi(shifts):
    p = ScanParams()
    h = p.band_height                                     # 102
    y0 = (shifts - 1) * h
    for end in (y0 + 10, y0 + 60):                        # the row starts at `end` in the band
        m = _row(250, 260, y0=end)
        assert sc.eor_scan(m, shifts, p) == float(end)
        assert sc.eor_scan(m, shifts, ScanParams(eor_method="argmax")) >= end
    # an empty band: its bottom row (the row ends below it), not its top
    empty = _row(250, 260, y0=shifts * h + 5)
    assert sc.eor_scan(empty, shifts, p) == float(min(shifts * h, H))
    # one pixel per row is below EOR_MIN_ROW_PX: no row either
    thin = _row(250, 260, width=1, y0=y0)
    assert sc.eor_scan(thin, shifts, p) == float(min(shifts * h, H))
    # two pixels per row is a row
    two = _row(250, 260, width=2, y0=y0 + 20)
    assert sc.eor_scan(two, shifts, p) == float(y0 + 20)


def test_eor_edge_takes_the_first_row_at_half_the_largest_and_argmax_the_largest():
    p = ScanParams(mask_level=0)                          # the mask's own values
    m = np.zeros((H, H), np.float32)
    m[30:40, 240:250] = 0.5                               # faint part: 5 per row
    m[40:60, 240:250] = 0.6                               # 6 per row: max 60... largest
    m[60:102, 240:250] = 1.0                              # largest: 10 per row
    assert sc.eor_scan(m, 1, p) == 30.0                   # 5 >= 0.5 * 10
    assert sc.eor_scan(m, 1, ScanParams(mask_level=0, eor_method="argmax")) == 60.0
    m[30:40] = 0.0
    m[30:40, 240:244] = 1.0                               # 4 per row < 5: not yet the row
    assert sc.eor_scan(m, 1, p) == 40.0


# ---- the support term and the confidence of a given line ---------------------------------------
def test_row_support_is_the_share_of_rows_seen_near_the_line():
    m = _row(250, 260, width=1, y1=H // 2)                # the row's upper half only
    assert sc.row_support(m, 250, 260) == pytest.approx(0.5)
    assert sc.row_support(m, 250, 260, 0, H // 2) == 1.0
    assert sc.row_support(m, 250, 260, H // 2) == 0.0
    assert sc.row_support(m, 250 + 3, 260 + 3) == pytest.approx(0.5)   # within 3 px
    assert sc.row_support(m, 250 + 4, 260 + 4) == 0.0                  # beyond
    assert sc.row_support(m, 250, 260, 10, 10) == 0.0                  # no rows
    faint = m * 0.49                                                   # below SUPPORT_LEVEL
    assert sc.row_support(faint, 250, 260) == 0.0
    assert sc.row_support(m * 0.5, 250, 260) == pytest.approx(0.5)
    # a line leaving the image: rows outside never count
    edge = np.zeros((H, H), np.float32)
    edge[:, 0] = 1.0
    assert sc.row_support(edge, -10, -10) == 0.0


def test_the_confidence_of_the_scans_own_line_is_the_scans_confidence():
    for full_support in (0.0, 0.5):
        for mask in (_row(250, 280, y1=H), _row(250, 280, y0=150), _row(290, 270, width=5)):
            p = ScanParams(full_support=full_support)
            det = triangle_scan(mask, p)
            assert det.valid
            m = prepare_mask(mask)
            contrast, conf = sc.line_confidences(m, det.anchor_x, det.bottom_x, det.shifts, p)
            assert conf == pytest.approx(det.confidence, abs=1e-6)
            assert sc.line_confidence(m, det.anchor_x, det.bottom_x, det.shifts, p) == conf
            if full_support == 0.0:
                assert contrast == conf
    # a row seen on a quarter of the rows below the anchor band: support 0.25 / 0.5 halves it
    m = prepare_mask(_row(256, 256, y0=0, y1=H))
    m[200:] = 0.0
    p = ScanParams()
    contrast, conf = sc.line_confidences(m, 256.0, 256.0, 0, p)
    assert conf == pytest.approx(contrast * min(1.0, (200 / H) / 0.5), rel=1e-6)
    # from a shifted band the support counts below it only
    _, conf1 = sc.line_confidences(m, 256.0, 256.0, 1, p)
    y0 = p.band_height
    assert conf1 == pytest.approx(contrast * min(1.0, ((200 - y0) / (H - y0)) / 0.5), rel=1e-6)


def test_the_refit_needs_an_eighth_of_the_rows():
    m = _row(250, 270, width=3, y1=H // 8 - 1)            # too few rows near the line
    assert sc._refine(m, 250.0, 270.0, 4.0) is None
    m = _row(250, 270, width=3, y1=H // 8 + 2)
    got = sc._refine(m, 250.0, 270.0, 4.0)
    assert got is not None and got[0] == pytest.approx(250, abs=0.6)
    # two passes: a start 3 px off the row converges onto it
    m = _row(250, 290, width=3)
    top, bottom = sc._refine(m, 253.0, 293.0, 4.0)
    assert top == pytest.approx(250, abs=0.3) and bottom == pytest.approx(290, abs=0.3)


# ---- the validity rules at their bounds ----------------------------------------------------
def test_anchor_threshold_is_inclusive_on_the_row_pixel_count():
    m = _row(256, 256, width=3, y0=0, y1=40)              # 40 row pixels per column in band 0
    m = _row(256, 256, width=3, y0=150, mask=m)           # and the rest below the band
    assert triangle_scan(m, ScanParams(anchor_threshold=40.0)).shifts == 0
    assert triangle_scan(m, ScanParams(anchor_threshold=40.5)).shifts == 1


def test_min_confidence_is_inclusive_on_the_line_contrast():
    m = _row(256, 256, width=1, value=1.0)
    m[H // 4:, :] = 0.0                  # line sum 128 = H / 4, less the median candidate's
    det = triangle_scan(m, ScanParams(full_support=0, anchor_threshold=10.0))
    c = det.confidence
    assert det.valid and 0 < c <= 1.0
    assert triangle_scan(m, ScanParams(full_support=0, anchor_threshold=10.0,
                                       min_confidence=c)).valid
    assert not triangle_scan(m, ScanParams(full_support=0, anchor_threshold=10.0,
                                           min_confidence=min(1.0, c + 0.01))).valid


def test_the_fallback_row_keeps_its_raw_line_for_the_tracker():
    m = _row(270, 280, y0=330)                            # every anchor band empty
    det = triangle_scan(m, ScanParams(fallback_anchor=270.0))
    assert not det.valid and det.shifts == SHIFTS_ALL_FAILED
    assert det.raw_anchor_x == 270.0 and abs(det.raw_bottom_x - 280) <= 1.5
    assert det.line_score > 0 and 0 < det.confidence
    assert det.eor_raw == float(3 * ScanParams().band_height)   # band 3 is empty too
    paper = triangle_scan(m, ScanParams(fallback_anchor=270.0, fallback_valid=True))
    assert paper.valid and paper.anchor_x == 270.0
    assert paper.confidence == pytest.approx(det.confidence)


# ---- mask preparation and the wide search's refusals -------------------------------------------
def test_prepare_mask_drops_alpha_reads_single_channels_and_clamps_negatives():
    rgba = np.zeros((512, 512, 4), np.uint8)
    rgba[5, 5] = (255, 0, 0, 255)                         # alpha is no colour channel
    assert prepare_mask(rgba)[5, 5] == pytest.approx(1 / 3)
    one = np.zeros((512, 512, 1), np.float32)
    one[7, 7] = 0.6
    assert prepare_mask(one)[7, 7] == pytest.approx(0.6)
    neg = np.full((512, 512), -0.5, np.float32)
    neg[3, 3] = 0.25
    m = prepare_mask(neg)
    assert m.min() == 0.0 and m[3, 3] == pytest.approx(0.25)
    b = np.zeros((256, 256), bool)
    b[10, 10] = True
    up = prepare_mask(b)
    assert up.dtype == np.float32 and set(np.unique(up)) == {0.0, 1.0} and up[20:22, 20:22].all()
    # probabilities are resized bilinearly (values between), integer masks by nearest neighbour
    f = np.zeros((256, 256), np.float32)
    f[:, 128:] = 1.0
    row = prepare_mask(f)[100]
    assert ((row > 0.0) & (row < 1.0)).any()
    i = (f * 255).astype(np.uint8)
    assert set(np.unique(prepare_mask(i))) == {0.0, 1.0}
    with pytest.raises(ValueError, match="mask is empty"):
        prepare_mask(np.zeros((0, 5)))
    with pytest.raises(ValueError, match=r"got shape \(4, 4, 2\)"):
        prepare_mask(np.zeros((4, 4, 2)))


def test_wide_scan_refuses_an_empty_mask_and_rows_whose_end_is_in_view():
    p = ScanParams(wide_search=True)
    assert sc.wide_scan(np.zeros((H, H), np.float32), p) is None
    full = _row(100, 300, width=5)                        # a full-height row at a large heading
    got = sc.wide_scan(full, p)
    assert got is not None and got[0] == pytest.approx(100, abs=2) and got[1] == pytest.approx(
        300, abs=2)
    assert 0.0 < got[3] <= 1.0
    lower = _row(100, 300, width=5, y0=int(0.3 * H))     # 70 % of the rows, none of the top band's
    assert sc.wide_scan(lower, p) is None
    top_only = _row(100, 300, width=5, y1=H // 4)         # seen on < 60 % of the rows
    assert sc.wide_scan(top_only, p) is None
