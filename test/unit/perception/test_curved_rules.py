"""perception/curved.py by its rules, on drawn masks (fast; the rendered fields are in
test_curved.py): which near-field line is taken (nearest W/2, or the scan's own row), its
support and confidence, the top band and the row's reach (with and without the end in view),
and when ``with_near_field`` replaces the scan's row and how it reports the row's end."""

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

from croprow_ros1 import SCAN_SIZE as H
from croprow_ros1.perception.curved import (
    END_MIN_ABOVE,
    NEAR_MIN_SUPPORT,
    near_field_scan,
    row_continues,
    trace_row,
    with_near_field,
)
from croprow_ros1.perception.detection import RowDetection
from croprow_ros1.perception.pipeline import PerceptionConfig
from croprow_ros1.perception.scan import row_support, triangle_scan

P = PerceptionConfig().scan  # the nodes' scan


def rows(lines, width=8, value=1.0, bg=0.0, blur=1.0):
    """Straight rows (top x at y = 0, bottom x at y = H - 1) drawn on a float mask."""
    m = np.full((H, H), bg, np.float32)
    for top, bottom in lines:
        cv2.line(m, (round(top), 0), (round(bottom), H - 1), value, width)
    return cv2.GaussianBlur(m, (0, 0), blur) if blur else m


def test_near_field_line_of_a_straight_row():
    top, bottom, score, conf, reach = near_field_scan(rows([(300.0, 256.0)]), P)
    assert (top, bottom) == pytest.approx((300.0, 256.0), abs=1.0)
    assert score == pytest.approx(H, rel=0.01)  # the lower half's sum, scaled to the height
    assert conf == pytest.approx(1.0)
    assert reach <= P.band_height // 2 + 8  # the row goes on to the top band


def test_the_row_nearest_the_centre_or_the_scans_own():
    m = rows([(230.0, 190.0), (370.0, 330.0)])  # bottoms 66 and 74 px off W/2
    assert near_field_scan(m, P)[1] == pytest.approx(190.0, abs=1.0)
    # the scan's row nearer W/2 than the nearest peak: the peak line of that row (within
    # 24 + 8 px), fitted on its near part
    assert near_field_scan(m, P, prefer=320.0)[1] == pytest.approx(330.0, abs=1.0)
    assert near_field_scan(m, P, prefer=300.0)[1] == pytest.approx(330.0, abs=1.0)
    # no peak line that near it (250: 60 and 80 px away): the nearest W/2
    assert near_field_scan(m, P, prefer=250.0)[1] == pytest.approx(190.0, abs=1.0)
    # the scan's row farther from W/2 than the nearest peak: the nearest W/2
    assert near_field_scan(m, P, prefer=335.0)[1] == pytest.approx(190.0, abs=1.0)
    assert near_field_scan(m, P, prefer=math.nan)[1] == pytest.approx(190.0, abs=1.0)


def test_a_peak_line_below_the_score_share_is_not_taken():
    # a faint central row beside a strong one: below peak_score_ratio of the best, not a peak
    m = np.maximum(rows([(300.0, 256.0)], value=0.55, width=3, blur=0),
                   rows([(150.0, 120.0)], width=12))
    assert near_field_scan(m, P)[1] == pytest.approx(120.0, abs=2.0)
    assert near_field_scan(m, replace(P, peak_score_ratio=0.1))[1] == \
        pytest.approx(256.0, abs=2.0)


def test_support_of_the_near_field():
    # gaps in the lower half: seen on >= NEAR_MIN_SUPPORT of its rows or no line
    for gap2, ok in ((10, True), (25, False)):
        m = rows([(300.0, 256.0)])
        m[300:330] = 0.0
        m[400:400 + gap2] = 0.0
        support = row_support(m, 300.0, 256.0, H // 2, H)
        assert (support >= NEAR_MIN_SUPPORT) is ok
        near = near_field_scan(m, P)
        assert (near is not None) is ok
        if ok:  # with full_support 1 the confidence is the contrast times the support
            conf = near_field_scan(m, replace(P, full_support=1.0))[3]
            assert conf == pytest.approx(support, abs=1e-6)
            assert near[3] == pytest.approx(1.0)


@pytest.mark.parametrize("value", [0.6, 0.65, 0.7, 0.9])
def test_confidence_is_the_line_contrast(value):
    # a row on an even background below the row level: contrast = the row's sum over the
    # background's, FULL_CONFIDENCE_CONTRAST (H / 4) for full confidence
    near = near_field_scan(rows([(300.0, 256.0)], value=value, bg=0.45, blur=0), P)
    assert near[3] == pytest.approx(min(1.0, (value - 0.45) * H / (H / 4)), abs=0.01)
    assert abs(near[1] - 256.0) < 6.0


def test_nothing_in_the_top_band_or_an_empty_mask_is_no_row():
    m = rows([(300.0, 256.0)])
    m[:P.band_height // 2 + 17] = 0.0  # nothing from the top band's middle down 17 rows
    assert near_field_scan(m, P) is None
    assert near_field_scan(np.zeros((H, H), np.float32), P, end_in_view=True) is None


@pytest.mark.parametrize("end, with_end_in_view", [(200, True), (150, True), (203, True),
                                                  (215, False), (240, False)])
def test_a_row_that_ends_in_view(end, with_end_in_view):
    m = rows([(300.0, 256.0)])
    m[:end] = 0.0
    assert near_field_scan(m, P) is None  # it does not reach the top band
    near = near_field_scan(m, P, end_in_view=True)
    # taken when it reaches END_MIN_ABOVE above the near field (row 256)
    assert (near is not None) is with_end_in_view
    if near is not None:
        assert near[4] == pytest.approx(end, abs=4) and near[4] <= H // 2 - END_MIN_ABOVE


def test_trace_follows_the_row_and_ends_where_it_does():
    m = rows([(300.0, 256.0)])
    m[:150] = 0.0
    x0 = 300.0 + (256.0 - 300.0) * 256 / (H - 1)
    assert trace_row(m, x0, 256, -44.0 / (H - 1), 51) == pytest.approx(152.0, abs=4)
    assert trace_row(m, x0, 256, -44.0 / (H - 1), 51, level=0.0) == pytest.approx(152.0, abs=4)
    assert not row_continues(m, x0, 256, -44.0 / (H - 1), 51)
    # a row that leaves the image on the left at y ~ 128
    side = rows([(-100.0, 300.0)])
    x0 = -100.0 + 400.0 * 256 / (H - 1)
    reach = trace_row(side, x0, 256, 400.0 / (H - 1), 51)
    assert 110 <= reach <= 140


# -- with_near_field ---------------------------------------------------------------------------

def scan_row(top, bottom, conf, **kw):
    return RowDetection.from_points(top, 0.0, bottom, H - 1.0, confidence=conf, **kw)


def test_a_good_scan_row_is_kept_as_it_is():
    m = rows([(300.0, 256.0)])
    for conf in (0.5, 0.9):  # the wide search's trigger: 0.5
        det = scan_row(100.0, 60.0, conf)
        assert with_near_field(m, det, P) is det
    weak = scan_row(100.0, 60.0, 0.49)
    assert with_near_field(m, weak, P) is not weak  # below it: the central row


def test_no_row_becomes_the_near_field_row():
    m = rows([(300.0, 256.0)])
    none = RowDetection.invalid(shifts=1, anchor_score=12.0)
    out = with_near_field(m, none, P)
    top, bottom, score, conf, _ = near_field_scan(m, P)
    assert out.valid and (out.anchor_x, out.bottom_x) == (top, bottom)
    assert (out.anchor_y, out.bottom_y) == (0.0, H - 1.0)
    assert (out.shifts, out.line_score, out.confidence, out.anchor_score) == (0, score, conf, 12.0)
    assert math.isnan(out.eor_raw)
    # a 0-255 mask is prepared first: the same row
    u8 = (m * 255).round().astype(np.uint8)
    assert with_near_field(u8, none, P).bottom_x == pytest.approx(bottom, abs=1.0)
    # no near-field row: the scan's detection
    empty = np.zeros((H, H), np.float32)
    assert with_near_field(empty, none, P) is none


def test_a_weak_scan_row_is_replaced_only_by_a_stronger_same_or_more_central_row():
    m = rows([(230.0, 190.0), (370.0, 330.0)])  # the near field's: 190 (nearest W/2)
    # the same row (bottom within 24 px), weaker: refitted
    out = with_near_field(m, scan_row(220.0, 205.0, 0.2), P)
    assert out.bottom_x == pytest.approx(190.0, abs=1.0) and out.confidence == pytest.approx(1.0)
    # a row elsewhere, farther from W/2 (400): the near-field row, nearer W/2
    assert with_near_field(m, scan_row(420.0, 400.0, 0.2), P).bottom_x == \
        pytest.approx(190.0, abs=1.0)
    # the scan's row is the other one and nearer W/2 than the near-field pick would be: its
    # own near part (prefer)
    assert with_near_field(m, scan_row(360.0, 320.0, 0.2), P).bottom_x == \
        pytest.approx(330.0, abs=1.0)
    # a weak row elsewhere but nearer W/2 than the near-field row: kept
    faint = rows([(230.0, 190.0)])
    det = scan_row(262.0, 250.0, 0.3)
    assert with_near_field(faint, det, P) is det
    # as confident as the near-field row: kept
    dense = rows([(300.0, 256.0)], bg=0.45, value=0.55, blur=0)
    conf = near_field_scan(dense, P)[3]
    same = scan_row(295.0, 250.0, conf)
    assert conf < 0.5 and with_near_field(dense, same, P) is same


@pytest.mark.parametrize("end, shifts", [(200, 2), (150, 2), (95, 1)])
def test_an_acquisition_with_the_rows_end_in_view(end, shifts):
    m = rows([(300.0, 256.0)])
    m[:end] = 0.0
    none = RowDetection.invalid(shifts=3)
    assert with_near_field(m, none, P, tracking=True) is none  # a followed row: the scan's
    out = with_near_field(m, none, P, tracking=False)
    if end > H // 2 - END_MIN_ABOVE:
        assert out is none
        return
    reach = near_field_scan(m, P, end_in_view=True)[4]
    # shifted as far as the row's end lies in the bands (1 per band height, at most max_shifts)
    assert out.valid and out.shifts == shifts == min(P.max_shifts,
                                                     max(1, math.ceil(reach / P.band_height)))
    assert out.eor_raw == reach
    assert with_near_field(m, none, replace(P, max_shifts=1), tracking=False).shifts == 1
    # the scan may not shift: no way to report the end, the scan's detection
    assert with_near_field(m, none, replace(P, max_shifts=0), tracking=False) is none
    # the scan's own shifted end of row is kept
    weak = scan_row(300.0, 256.0, 0.1, shifts=1, eor_raw=123.0)
    out = with_near_field(m, weak, P, tracking=False)
    assert (out.shifts, out.eor_raw) == (1, 123.0)
    weak = scan_row(300.0, 256.0, 0.1, shifts=1, eor_raw=math.nan)
    assert with_near_field(m, weak, P, tracking=False).eor_raw == reach



def test_a_weak_shifted_row_while_following_is_refitted_on_the_near_field():
    """The row's end in view and the row leaning left of the centre (top 170, bottom 198): the
    triangle from the shifted anchor (at the image top) holds bottoms >= 0.4 H only, so the
    scan's line scores a fraction of the row; while following, the near field's line of the
    same row replaces it and the scan's shifts and end of row stay."""
    m = rows([(170.0, 198.0)], width=10, value=0.9, blur=2.0)
    m[:120] = 0.0
    det = triangle_scan(m, P)
    assert det.valid and det.shifts == 1 and det.confidence < 0.5 and det.line_score < 100
    out = with_near_field(m, det, P, tracking=True)
    assert (out.anchor_x, out.bottom_x) == pytest.approx((170.0, 198.0), abs=1.0)
    assert out.confidence > 0.9 and (out.shifts, out.eor_raw) == (det.shifts, det.eor_raw)
    # a weak shifted row elsewhere (another row, end in view): while following, the scan's
    other = scan_row(330.0, 320.0, 0.2, shifts=1, eor_raw=102.0)
    assert with_near_field(m, other, P, tracking=True) is other
    # an unshifted weak row is no row whose end is in view: the old rule (rows going on up)
    flat = scan_row(det.anchor_x, det.bottom_x, det.confidence, shifts=0)
    assert with_near_field(m, flat, P, tracking=True) is flat

# -- the trace's rules at their bounds ---------------------------------------------------------

def full_row(top=300.0, bottom=256.0, **kw):
    m = rows([(top, bottom)], **kw)
    x0 = top + (bottom - top) * 256 / (H - 1)
    return m, x0, (bottom - top) / (H - 1)


def test_trace_levels():
    # the row pixels at ``level`` (0: the mask at 0.5)
    m, x0, slope = full_row(value=0.6, blur=0)
    assert row_continues(m, x0, 256, slope, 51)                 # default level 0.5
    assert not row_continues(m, x0, 256, slope, 51, level=0.8)  # 0.6 is no row at 0.8
    assert trace_row(m, x0, 256, slope, 51, level=0.8) == 256.0
    faint, x0, slope = full_row(value=0.3, blur=0)
    assert not row_continues(faint, x0, 256, slope, 51, level=0.0)  # 0: the mask at 0.5
    half, x0, slope = full_row(value=0.5, blur=0)
    assert row_continues(half, x0, 256, slope, 51, level=0.0)       # 0.5 is a row pixel


def test_trace_gap_bound_and_a_slanted_row_across_a_gap():
    m, x0, slope = full_row()
    m[213:253] = 0.0  # the samples 252 ... 216 (40 rows above the start) empty, 212 not
    assert row_continues(m, x0, 256, slope, 51)
    m[209:213] = 0.0  # 44 rows: no row
    assert not row_continues(m, x0, 256, slope, 51)
    # a slanted row (0.5 px per row) across a 30-row gap: the prediction follows its slope
    s, x0, slope = full_row(top=100.0, bottom=355.5)
    s[200:232] = 0.0
    assert row_continues(s, x0, 256, slope, 51)


def test_trace_follows_a_bend_on_its_own_direction():
    m = np.zeros((H, H), np.float32)
    ys = np.arange(H)
    xs = 256 + 0.0006 * (H - 1 - ys) ** 2  # bends 157 px to the right at the top
    cv2.polylines(m, [np.column_stack([xs, ys]).astype(np.int32)], False, 1.0, 6)
    assert row_continues(m, float(xs[256]), 256, -2 * 0.0006 * (H - 1 - 256), 51)


def test_trace_keeps_the_row_nearest_its_prediction():
    # a branch leaving the row's left side up to y = 100, 60 px away at its end: the trace
    # stays on the row (nearest the prediction) and reaches the top band
    m, x0, slope = full_row(width=4, blur=0)
    cv2.line(m, (round(x0 - 9), 256), (round(300.0 + slope * 100 - 60), 100), 1.0, 4)
    assert row_continues(m, x0, 256, slope, 51)


@pytest.mark.parametrize("end, goes_on", [(45, True), (54, True), (58, False)])
def test_a_row_must_reach_within_two_trace_steps_of_the_top_band(end, goes_on):
    # y_top: the top band's middle (51); the trace samples 256, 252, ..., 52, 51
    m, x0, slope = full_row()
    m[:end] = 0.0
    assert row_continues(m, x0, 256, slope, P.band_height // 2) is goes_on
    assert (near_field_scan(m, P) is not None) is goes_on
    det = with_near_field(m, RowDetection.invalid(), P, tracking=False)
    assert det.valid
    if goes_on:  # not the row's end in view: shifts 0
        assert det.shifts == 0 and math.isnan(det.eor_raw)
    else:        # the end in view (reach 60): one band shifted, the end at its reach
        assert det.shifts == 1 and det.eor_raw == 60.0


def test_thin_row_is_fitted_to_the_pixel():
    m = rows([(301.0, 257.0)], width=1, blur=0)
    top, bottom, *_ = near_field_scan(m, P)
    assert (top, bottom) == (301.0, 257.0)


def test_confidence_without_the_support_term():
    m = rows([(300.0, 256.0)])
    m[300:330] = 0.0
    m[400:410] = 0.0
    assert near_field_scan(m, replace(P, full_support=0.0))[3] == pytest.approx(1.0)
    # with_near_field passes its scan parameters on
    full = replace(P, full_support=1.0)
    out = with_near_field(m, RowDetection.invalid(), full)
    assert out.confidence == pytest.approx(row_support(m, out.anchor_x, out.bottom_x, H // 2, H))


def test_a_following_row_with_its_end_in_view_stays_the_scans_by_default():
    m = rows([(300.0, 256.0)])
    m[:150] = 0.0
    none = RowDetection.invalid(shifts=3)
    assert with_near_field(m, none, P) is none  # tracking=True by default


def test_more_central_counts_from_the_image_centre():
    # the near-field row 74 px off W/2 (bottom 330), the scan's weak row elsewhere 76 px off
    # (bottom 180): the near-field row is nearer W/2 and replaces it
    m = rows([(370.0, 330.0)])
    out = with_near_field(m, scan_row(200.0, 180.0, 0.2), P)
    assert out.bottom_x == pytest.approx(330.0, abs=1.0)


def test_the_scans_own_end_of_row_of_either_shift_is_kept():
    m = rows([(300.0, 256.0)])
    m[:150] = 0.0
    for shifts in (1, 2):
        weak = scan_row(300.0, 256.0, 0.1, shifts=shifts, eor_raw=123.0)
        out = with_near_field(m, weak, P, tracking=False)
        assert (out.shifts, out.eor_raw) == (shifts, 123.0)
