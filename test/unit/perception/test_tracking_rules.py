"""perception/tracking.py by its rules, on detections given as numbers and small drawn masks:
the scalar Kalman filter on the line's two ends (its numbers from the stated model), the gate
on both ends and its bound, what a frame without the tracked row reports, the switch and coast
counts, the fallback line's continuation, the end of the row, the re-search near the track
(its score share against the frame's row or the track's, the contrast it asks, the refit) and
``search_line``'s grid and image bounds."""

import math

import cv2
import numpy as np
import pytest

from croprow_ros1.perception.detection import RowDetection
from croprow_ros1.perception.scan import SHIFTS_ALL_FAILED, ScanParams
from croprow_ros1.perception.tracking import RowTracker, TrackParams, search_line, sequence_stats

H = 512


def det_at(top, bottom, **kw):
    kw.setdefault("confidence", 0.8)
    kw.setdefault("line_score", 300.0)
    return RowDetection.from_points(top, 0.0, bottom, H - 1.0, **kw)


def kalman(first, meas, q, r):
    """The scalar constant-position Kalman filter of one end, as the module describes it."""
    x, p = first, r * r
    out = []
    for z in meas:
        p += q * q
        k = p / (p + r * r)
        x += k * (z - x)
        p *= 1 - k
        out.append(x)
    return out


@pytest.mark.parametrize("q, r", [(8.0, 4.0), (2.0, 6.0)])
def test_filter_numbers_follow_the_model(q, r):
    tops, bottoms = [240.0, 244.0, 238.0, 247.0, 250.0], [190.0, 185.0, 196.0, 193.0, 199.0]
    tr = RowTracker(TrackParams(process_px=q, measurement_px=r, gate_px=40.0))
    first = tr.update(None, det_at(tops[0], bottoms[0]))
    assert first.tracked and (first.anchor_x, first.bottom_x) == (tops[0], bottoms[0])
    want_t = kalman(tops[0], tops[1:], q, r)
    want_b = kalman(bottoms[0], bottoms[1:], q, r)
    for i, (t, b) in enumerate(zip(tops[1:], bottoms[1:])):
        out = tr.update(None, det_at(t, b, confidence=0.5 + 0.1 * i, line_score=200.0 + i,
                                     shifts=i % 3, anchor_score=7.0 + i, eor_raw=300.0 + i))
        assert out.valid and out.tracked
        assert (out.anchor_x, out.bottom_x) == pytest.approx((want_t[i], want_b[i]), abs=1e-9)
        assert (out.anchor_y, out.bottom_y) == (0.0, H - 1.0)
        # the frame's own row in raw_*, its confidence, scores, shifts and end of row kept
        assert (out.raw_valid, out.raw_anchor_x, out.raw_bottom_x) == (True, t, b)
        assert out.confidence == pytest.approx(0.5 + 0.1 * i)
        assert (out.line_score, out.shifts, out.anchor_score, out.eor_raw) == \
            (200.0 + i, i % 3, 7.0 + i, 300.0 + i)
    assert tr.score == 203.0 and tr.age == 5


def test_the_gate_holds_both_ends_and_its_bound():
    for top, bottom, inside in ((250.0, 190.0, True), (250.0, 150.0, True),
                                (210.0, 230.0, True), (250.0, 231.0, False),
                                (199.0, 190.0, False), (280.0, 230.0, True),
                                (281.0, 230.0, False)):
        tr = RowTracker(TrackParams(gate_px=40.0, switch_after=5))
        tr.update(None, det_at(240.0, 190.0))
        out = tr.update(None, det_at(top, bottom))
        assert out.valid is inside, (top, bottom)


def test_a_frame_without_the_tracked_row_reports_no_row_with_its_own_fields():
    tr = RowTracker(TrackParams(switch_after=3))
    tr.update(None, det_at(240.0, 190.0))
    other = det_at(420.0, 440.0, confidence=0.9, line_score=321.0, shifts=2, anchor_score=55.0,
                   eor_raw=260.0, width=H, height=H)
    other.eor_filtered = 255.0
    out = tr.update(None, other)
    assert not out.valid and out.tracked is False
    assert math.isnan(out.anchor_x) and math.isnan(out.bottom_x)
    assert (out.shifts, out.width, out.height, out.anchor_score) == (2, H, H, 55.0)
    assert (out.eor_raw, out.eor_filtered, out.eor_detected) == (260.0, 255.0, False)
    assert (out.line_score, out.confidence) == (321.0, 0.9)
    assert (out.raw_valid, out.raw_anchor_x, out.raw_bottom_x) == (True, 420.0, 440.0)
    assert tr.active and tr.misses == 1 and tr.elsewhere == 1
    # an invalid frame passes on its own raw line
    none = RowDetection.invalid(shifts=1)
    none.raw_anchor_x, none.raw_bottom_x = 111.0, 122.0
    out = tr.update(None, none)
    assert (out.raw_valid, out.raw_anchor_x, out.raw_bottom_x) == (False, 111.0, 122.0)


def test_without_a_track_an_invalid_frame_stays_invalid_with_its_raw_line():
    none = RowDetection.invalid(shifts=2)
    none.raw_anchor_x, none.raw_bottom_x = 100.0, 130.0
    tr = RowTracker()
    out = tr.update(None, none)
    assert not out.valid and out.tracked is False and not tr.active
    assert (out.raw_valid, out.raw_anchor_x, out.raw_bottom_x) == (False, 100.0, 130.0)


def test_switch_needs_consecutive_frames_elsewhere():
    tr = RowTracker(TrackParams(switch_after=2, max_coast=10))
    tr.update(None, det_at(240.0, 190.0))
    far = det_at(420.0, 440.0)
    assert not tr.update(None, far).valid          # 1 elsewhere
    assert not tr.update(None, RowDetection.invalid()).valid  # no row: the count starts over
    assert not tr.update(None, far).valid          # 1 elsewhere again
    out = tr.update(None, far)                     # 2: the track moves there
    assert out.valid and out.tracked and out.bottom_x == 440.0
    assert tr.state.tolist() == [420.0, 440.0] and tr.misses == 0 and tr.elsewhere == 0
    assert tr.age == 1 and tr.var.tolist() == [16.0, 16.0]  # a new track: the measurement's


@pytest.mark.parametrize("coast", [0, 2])
def test_the_track_coasts_max_coast_frames_then_ends(coast):
    tr = RowTracker(TrackParams(max_coast=coast))
    tr.update(None, det_at(240.0, 190.0))
    for _ in range(coast):
        tr.update(None, RowDetection.invalid())
        assert tr.active
    tr.update(None, RowDetection.invalid())
    assert not tr.active
    # a row within the old gate now starts a new track (no filter memory)
    out = tr.update(None, det_at(250.0, 200.0))
    assert out.tracked and (out.anchor_x, out.bottom_x) == (250.0, 200.0)


def ending(top, bottom, conf=0.3):
    d = RowDetection.invalid(shifts=SHIFTS_ALL_FAILED)
    d.raw_anchor_x, d.raw_bottom_x, d.confidence, d.line_score = top, bottom, conf, 150.0
    return d


def test_the_fallback_line_continues_the_track_inside_the_gate_only():
    tr = RowTracker()
    tr.update(None, det_at(240.0, 190.0))
    out = tr.update(None, ending(244.0, 193.0))
    assert out.valid and out.tracked and out.shifts == SHIFTS_ALL_FAILED
    assert out.confidence == 0.3 and not out.raw_valid
    assert (out.anchor_x, out.bottom_x) == pytest.approx(tuple(
        kalman(v0, [v1], 8.0, 4.0)[0] for v0, v1 in ((240.0, 244.0), (190.0, 193.0))))
    assert not tr.update(None, ending(300.0, 193.0)).valid        # outside the gate
    tr2 = RowTracker()
    tr2.update(None, det_at(240.0, 190.0))
    assert not tr2.update(None, ending(math.nan, 193.0)).valid   # no raw line
    assert not tr2.update(None, ending(240.0, math.inf)).valid


def test_the_end_of_row_frame_carries_the_row_then_the_track_ends():
    tr = RowTracker()
    tr.update(None, det_at(240.0, 190.0))
    last = det_at(242.0, 191.0)
    last.eor_detected, last.eor_filtered = True, 240.0
    out = tr.update(None, last)
    assert out.valid and out.eor_detected and out.eor_filtered == 240.0
    assert not tr.active
    # also when that frame holds no row: the track ends
    tr.update(None, det_at(240.0, 190.0))
    gone = RowDetection.invalid()
    gone.eor_detected = True
    out = tr.update(None, gone)
    assert not out.valid and out.eor_detected and not tr.active  # the machine acts on it


# -- the re-search near the track --------------------------------------------------------------

def row_mask(top, bottom, value=1.0, width=8, blur=1.0):
    m = np.zeros((H, H), np.float32)
    cv2.line(m, (round(top), 0), (round(bottom), H - 1), value, width)
    return cv2.GaussianBlur(m, (0, 0), blur) if blur else m


def tracked_on(mask, top, bottom, **params):
    params.setdefault("switch_after", 3)  # a row elsewhere does not move the track at once
    tr = RowTracker(TrackParams(**params))
    tr.update(mask, det_at(top, bottom, line_score=search_line(mask, top, bottom, 0, 1)[2]))
    return tr


def test_refound_row_needs_its_share_of_the_frames_row_score():
    m = row_mask(236.0, 186.0)
    s = search_line(m, 236.0, 186.0, 36.0, 3.0)[2]
    for ratio in (0.6, 0.9):
        for factor, found in ((0.99, True), (1.01, False)):
            tr = tracked_on(m, 236.0, 186.0, min_score_ratio=ratio)
            other = det_at(420.0, 440.0, line_score=factor * s / ratio)
            out = tr.update(m, other)
            assert out.valid is found, (ratio, factor)
            if found:
                assert out.tracked and abs(out.bottom_x - 186.0) < 3.0
                assert out.line_score == other.line_score  # the frame's scores are passed on


def test_refound_row_without_a_frame_row_needs_the_tracks_last_score():
    m = row_mask(236.0, 186.0)
    for last, found in ((300.0, True), (1e5, False), (0.0, False)):
        tr = tracked_on(m, 236.0, 186.0)
        tr.score = last
        out = tr.update(m, RowDetection.invalid(shifts=1))
        assert out.valid is found, last


def test_refound_row_needs_the_scans_contrast():
    # an even smear: every line near the track sums alike (no contrast): no row; a clear row
    # is one
    clear = row_mask(236.0, 186.0, 1.0)
    scan = ScanParams(min_confidence=0.3)
    for m, found in ((np.full((H, H), 0.45, np.float32), False), (clear, True)):
        tr = RowTracker(TrackParams(min_score_ratio=0.1, switch_after=3), scan=scan)
        tr.update(clear, det_at(236.0, 186.0, line_score=100.0))
        out = tr.update(m, det_at(420.0, 440.0, line_score=100.0))
        assert out.valid is found
        if found:
            assert out.confidence > scan.min_confidence


def test_refound_row_is_refitted_off_the_search_grid():
    # the row's ends at 1 px off the 3 px search grid: the refit puts it there, no refit keeps
    # the grid line
    m = row_mask(237.0, 187.0, width=4, blur=0.8)
    fits = {}
    for refine in (4.0, 0.0):
        tr = tracked_on(m, 236.0, 186.0, refine_px=refine, search_step_px=3.0, search_px=3.0)
        tr.state = np.array([235.0, 185.0])  # the track, off the row by 2 px
        out = tr.update(m, det_at(420.0, 440.0, line_score=1.0))
        fits[refine] = out
    assert fits[4.0].valid and fits[0.0].valid
    k = kalman(235.0, [237.0], 8.0, 4.0)[0]  # the filter's step from the track to the row
    assert fits[4.0].anchor_x == pytest.approx(k, abs=0.3)
    assert abs(fits[0.0].anchor_x - k) > 0.5


def test_no_mask_or_a_fallback_frame_is_not_searched():
    m = row_mask(236.0, 186.0)
    tr = tracked_on(m, 236.0, 186.0, switch_after=3)
    assert not tr.update(None, det_at(420.0, 440.0, line_score=1.0)).valid  # no mask
    tr = tracked_on(m, 236.0, 186.0, switch_after=3)
    far = ending(420.0, 440.0)
    assert not tr.update(m, far).valid  # the fallback line elsewhere: no search


# -- search_line -------------------------------------------------------------------------------

def test_search_line_grid_reaches_its_bounds_and_scales_to_the_height():
    m = row_mask(250.0, 200.0, width=1, blur=0)
    top, bottom, score = search_line(m, 240.0, 190.0, 10.0, 2.0)  # the row at +10: the edge
    assert (top, bottom) == (250.0, 200.0)
    assert score == pytest.approx(H, rel=0.02)  # every 4th row, scaled to all 512
    top, bottom, _ = search_line(m, 260.0, 210.0, 10.0, 5.0)  # the row at -10
    assert (top, bottom) == (250.0, 200.0)


def test_search_line_counts_nothing_outside_the_image():
    m = np.ones((H, H), np.float32)
    # lines that run outside the image on the left / right: their outside part is no row
    for top, bottom in ((-100.0, 20.0), (H + 80.0, H - 30.0)):
        _, _, score = search_line(m, top, bottom, 0.0, 1.0)
        inside = sum(1 for y in range(0, H, 4)
                     if 0 <= round(top + (bottom - top) * y / (H - 1)) < H)
        assert score == pytest.approx(inside * H / 128, abs=1e-3)
        assert 0 < inside < 40


# -- counts after a corrected frame, the output's flags and sizes ------------------------------

def test_counts_start_over_after_each_frame_of_the_row():
    tr = RowTracker(TrackParams(max_coast=2, switch_after=2))
    tr.update(None, det_at(240.0, 190.0))
    tr.update(None, det_at(241.0, 191.0))   # corrected: no misses, nothing elsewhere
    assert (tr.misses, tr.elsewhere) == (0, 0)
    assert not tr.update(None, det_at(420.0, 440.0)).valid  # 1 elsewhere: no switch yet
    tr.update(None, det_at(242.0, 191.0))   # the row again
    assert (tr.misses, tr.elsewhere) == (0, 0)
    for _ in range(2):
        tr.update(None, RowDetection.invalid())
        assert tr.active                    # 2 frames of coast
    tr.update(None, RowDetection.invalid())
    assert not tr.active


@pytest.mark.parametrize("shifts", [0, 1, 2])
def test_a_raw_line_of_a_frame_without_a_row_is_no_row_unless_the_fallback(shifts):
    tr = RowTracker(TrackParams(switch_after=3))
    tr.update(None, det_at(240.0, 190.0))
    d = RowDetection.invalid(shifts=shifts)
    d.raw_anchor_x, d.raw_bottom_x = 241.0, 190.0  # inside the gate, but not the fallback line
    assert not tr.update(None, d).valid


def test_the_tracked_flag_is_the_trackers_and_the_sizes_the_frames():
    tr = RowTracker(TrackParams(switch_after=2))
    first = det_at(300.0, 250.0, width=640, height=480, tracked=True)
    out = tr.update(None, first)
    assert out.tracked is True and (out.width, out.height) == (640, 480)
    assert (out.raw_valid, out.raw_anchor_x, out.raw_bottom_x) == (True, 300.0, 250.0)
    nxt = RowDetection.from_points(302.0, 0.0, 251.0, 479.0, width=640, height=480,
                                   confidence=0.8, line_score=300.0)
    out = tr.update(None, nxt)
    assert out.tracked is True and (out.width, out.height, out.bottom_y) == (640, 480, 479.0)
    far = RowDetection.from_points(600.0, 0.0, 620.0, 479.0, width=640, height=480,
                                   confidence=0.8, line_score=300.0, tracked=True)
    out = tr.update(None, far)
    assert out.tracked is False and not out.valid and (out.width, out.height) == (640, 480)
    out = tr.update(None, far)  # the switch: the new track's first frame
    assert out.tracked is True and out.valid
    assert (out.raw_valid, out.raw_anchor_x, out.raw_bottom_x) == (True, 600.0, 620.0)
    # no track, no row: not tracked whatever the input said
    lost = RowDetection.invalid()
    lost.tracked = True
    assert RowTracker().update(None, lost).tracked is False


def test_a_stub_too_short_to_refit_keeps_the_search_line():
    # the tracked row only on the image's lowest 40 rows: too few for the refit (None), the
    # re-search's grid line is used as it is (or no row) but never a failure
    m = row_mask(236.0, 186.0)
    m[: H - 40] = 0.0
    tr = RowTracker(TrackParams(switch_after=3, min_score_ratio=0.1),
                    scan=ScanParams(min_confidence=0.0))
    tr.update(m, det_at(236.0, 186.0, line_score=1000.0))
    out = tr.update(m, det_at(420.0, 440.0, line_score=10.0))
    assert out.valid and out.tracked and abs(out.bottom_x - 186.0) < 4.0


def test_search_line_reads_the_image_edge_columns():
    for col in (0, H - 1):
        m = np.zeros((H, H), np.float32)
        m[:, col] = 1.0
        _, _, score = search_line(m, float(col), float(col), 0.0, 1.0)
        assert score == pytest.approx(H)


def test_sequence_stats_jumps_are_steps_over_the_bound():
    assert sequence_stats([0.0, 100.0, 200.0])["jumps"] == 0        # exactly 100: no jump
    assert sequence_stats([0.0, 100.5, 201.0])["jumps"] == 2
    assert sequence_stats([0.0, 50.0], jump_px=49.0)["jumps"] == 1
