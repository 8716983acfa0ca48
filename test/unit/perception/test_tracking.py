"""Row tracking over frames: the followed row is kept when two rows are about equally central."""

import math

import cv2
import numpy as np
import pytest

from croprow_ros1.perception.detection import RowDetection
from croprow_ros1.perception.pipeline import PerceptionConfig, RowPerception
from croprow_ros1.perception.scan import ScanParams, triangle_scan
from croprow_ros1.perception.tracking import RowTracker, TrackParams, search_line, sequence_stats

H = 512


def two_rows(strength_a: float, strength_b: float, shift: float = 0.0) -> np.ndarray:
    """Two rows straddling the centre (bottoms 186 and 326 + shift), as a probability mask."""
    m = np.zeros((H, H), np.float32)
    cv2.line(m, (round(236 + shift), 0), (round(186 + shift), H - 1), strength_a, 8)
    cv2.line(m, (round(276 + shift), 0), (round(326 + shift), H - 1), strength_b, 8)
    return cv2.GaussianBlur(m, (0, 0), 1.5)


def test_search_line_finds_the_nearby_row():
    m = two_rows(1.0, 1.0)
    top, bottom, score = search_line(m, 240.0, 190.0, 20.0, 2.0)
    assert abs(top - 236) <= 2 and abs(bottom - 186) <= 2 and score > 0.5 * H


def test_tracker_keeps_the_row_when_the_scan_flips():
    rng = np.random.default_rng(0)
    tracker, scan = RowTracker(), ScanParams(refine_px=4)
    raw, tracked = [], []
    for _ in range(40):
        a, b = (1.0, 0.85) if rng.random() < 0.5 else (0.85, 1.0)
        m = two_rows(a, b, shift=rng.normal(0, 1.5))
        det = triangle_scan(m, scan)
        out = tracker.update(m, det)
        raw.append(out.raw_bottom_x)
        tracked.append(out.bottom_x if out.valid else math.nan)
    s_raw, s_tr = sequence_stats(raw, 100), sequence_stats(tracked, 100)
    assert s_raw["jumps"] >= 10          # the frame's own scan flips between the rows
    assert s_tr["jumps"] == 0 and s_tr["frames_with_row"] == 40
    assert all(abs(b - tracked[0]) < 12 for b in tracked)


def test_tracker_reports_no_row_when_the_frame_has_none_and_ends_the_track():
    tracker = RowTracker(TrackParams(max_coast=2))
    m = two_rows(1.0, 0.0)
    assert tracker.update(m, triangle_scan(m)).valid
    empty = np.zeros((H, H), np.float32)
    for _ in range(3):
        out = tracker.update(empty, triangle_scan(empty))
        assert not out.valid and not out.tracked and math.isnan(out.bottom_x)
    assert not tracker.active


def test_tracker_moves_to_another_row_after_switch_after_frames():
    tracker = RowTracker(TrackParams(switch_after=3))
    m_a, m_b = two_rows(1.0, 0.0), two_rows(0.0, 1.0)
    first = tracker.update(m_a, triangle_scan(m_a))
    outs = [tracker.update(m_b, triangle_scan(m_b)) for _ in range(3)]
    assert [o.valid for o in outs] == [False, False, True]  # not the followed row: no row, then switch
    assert outs[-1].bottom_x > 300 and first.bottom_x < 230  # from the left row to the right one


def test_reset_and_end_of_row_end_the_track():
    tracker = RowTracker()
    m = two_rows(1.0, 0.0)
    tracker.update(m, triangle_scan(m))
    tracker.reset()
    assert not tracker.active
    tracker.update(m, triangle_scan(m))
    det = triangle_scan(m)
    det.eor_detected = True
    out = tracker.update(m, det)
    assert out.valid and out.tracked  # the frame that fires the exit still carries the row
    assert not tracker.active  # ... and the next row starts a new track


def test_fallback_row_continues_only_the_followed_row():
    from croprow_ros1.evaluation.synthetic import draw_rows
    from croprow_ros1.perception.scan import SHIFTS_ALL_FAILED

    full = draw_rows(256, 250, 190, -250).astype(np.float32)
    ending = draw_rows(256, 250, 190, -250, y_end=330).astype(np.float32)  # no anchor band holds it
    alone = triangle_scan(ending)
    assert alone.shifts == SHIFTS_ALL_FAILED and not alone.valid and math.isfinite(alone.raw_bottom_x)
    assert not RowTracker().update(ending, alone).valid  # no track: no row to steer by
    tracker = RowTracker()
    tracker.update(full, triangle_scan(full))
    out = tracker.update(ending, triangle_scan(ending))
    assert out.valid and out.tracked and out.shifts == SHIFTS_ALL_FAILED
    assert abs(out.bottom_x - 256) < 6


def test_perception_sequence_tracks_and_reset_forgets():
    p = RowPerception(PerceptionConfig(detector="exg"))  # the mask path needs no model
    m = two_rows(1.0, 0.9)
    assert p.process_mask(m).tracked
    assert p.tracker.active
    p.reset()
    assert not p.tracker.active
    untracked = RowPerception(PerceptionConfig(detector="exg", track=None))
    det = untracked.process_mask(m)
    assert det.valid and not det.tracked


def test_params_and_stats_validation():
    with pytest.raises(ValueError):
        TrackParams(gate_px=0)
    with pytest.raises(ValueError):
        TrackParams(min_score_ratio=1.5)
    s = sequence_stats([100.0, 300.0, math.nan, 310.0, 312.0])
    assert s == {"frames": 5, "frames_with_row": 4, "pairs": 2, "jumps": 1,
                 "median_step_px": 101.0, "p95_step_px": pytest.approx(190.1)}
    assert isinstance(RowDetection().tracked, bool)


def test_row_refound_near_the_track_reports_its_own_confidence():
    """The frame's scan took a weak line elsewhere (a faded far field near the row's end); the
    tracked row, found again near the track, is reported with its own line's confidence, not
    the weak line's (which stopped the robot on a good row)."""
    tracker = RowTracker()
    m = two_rows(1.0, 0.0)
    first = tracker.update(m, triangle_scan(m, ScanParams(refine_px=4)))
    assert first.valid and first.confidence > 0.9
    weak = RowDetection.from_points(120.0, 0.0, 60.0, 511.0, confidence=0.02, line_score=40.0)
    out = tracker.update(m, weak)
    assert out.valid and out.tracked and abs(out.bottom_x - 186) < 4
    assert out.confidence > 0.9


def _row_end_with_neighbour_apex(central: float = 0.8, y_end: int = 150) -> np.ndarray:
    """A frame near the row's end as the U-Net paints it: the central row (bottom 256) ends at
    ``y_end``; the left neighbour's upper part bends upright into the anchor columns (thick,
    more row pixels per column in the first shifted band than the central row) and runs off
    slanted to the image's left edge."""
    m = np.zeros((H, H), np.float32)
    if central > 0:
        cv2.line(m, (262, y_end), (256, H - 1), central, 8)
    cv2.line(m, (135, 102), (135, 205), 0.9, 12)
    cv2.line(m, (135, 205), (20, H - 1), 0.9, 10)
    return cv2.GaussianBlur(m, (0, 0), 1.0)


def test_row_refound_near_the_track_when_the_frame_scan_found_none():
    """The scan's anchor lands on a neighbour's upright part whose line has no contrast (the
    frame holds no valid row); the followed row, still there as strong, is found near the
    track (it stopped the robot mid-row with a clear row in the mask). A frame without it, or
    with only a trace of it, still gives no row."""
    scan = ScanParams(refine_px=4, wide_search=True)
    full = np.zeros((H, H), np.float32)
    cv2.line(full, (262, 0), (256, H - 1), 0.8, 8)
    full = cv2.GaussianBlur(full, (0, 0), 1.0)
    m = _row_end_with_neighbour_apex()
    alone = triangle_scan(m, scan)
    assert not alone.valid and alone.shifts == 1  # the anchor is the neighbour's, no line
    tracker = RowTracker(scan=scan)
    assert tracker.update(full, triangle_scan(full, scan)).valid
    out = tracker.update(m, alone)
    assert out.valid and out.tracked and out.shifts == 1
    assert abs(out.bottom_x - 256) < 4 and abs(out.anchor_x - 262) < 6
    assert out.confidence > 0.5 and not out.raw_valid
    for gone in (_row_end_with_neighbour_apex(central=0.0),
                 _row_end_with_neighbour_apex(central=0.25)):
        tracker = RowTracker(scan=scan)
        tracker.update(full, triangle_scan(full, scan))
        det = triangle_scan(gone, scan)
        assert not det.valid
        assert not tracker.update(gone, det).valid


def test_a_line_without_contrast_near_the_track_holds_no_track():
    """Near the track only a broad smear (every line there sums alike: no line contrast, no
    row) while the frame's scan sees a row elsewhere: the track moves to that row. (After a
    headland turn such a line, dragged along by the search, held the track for seconds while
    the scan saw the target row.)"""
    tracker = RowTracker()
    m = two_rows(1.0, 0.0, shift=70.0)
    first = tracker.update(m, triangle_scan(m, ScanParams(refine_px=4)))
    assert first.valid
    smear = np.zeros((H, H), np.float32)
    smear[:, 60:470] = 0.6
    elsewhere = RowDetection.from_points(420.0, 0.0, 440.0, 511.0, confidence=0.9,
                                         line_score=300.0)
    out = tracker.update(smear, elsewhere)
    assert out.valid and out.tracked and abs(out.bottom_x - 440.0) < 1e-6
