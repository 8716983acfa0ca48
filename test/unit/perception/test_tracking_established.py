"""Row tracking: an established track on a followed row with gaps is not taken by a dense
neighbour in one frame's scan (``TrackParams.hold_after``), while a young track (a headland
turn's sweep, a re-acquisition) and a track farther from the image centre than the frame's row
still move as before."""

import cv2
import numpy as np
import pytest

from croprow_ros1.perception.detection import RowDetection
from croprow_ros1.perception.tracking import RowTracker, TrackParams, search_line

H = 512


def field(followed_x: float, neighbour=((150, 0), (40, H - 1))) -> np.ndarray:
    """A followed upright row at ``followed_x`` with every other 64 px missing and a dense
    neighbour line (default: slanting in from the left, bottom 40, top 150)."""
    m = np.zeros((H, H), np.float32)
    cv2.line(m, neighbour[0], neighbour[1], 1.0, 8)
    x = round(followed_x)
    for y0 in range(0, H, 128):
        cv2.line(m, (x, y0), (x, min(H - 1, y0 + 63)), 1.0, 8)
    return cv2.GaussianBlur(m, (0, 0), 1.5)


def row_at(m: np.ndarray, top: float, bottom: float) -> RowDetection:
    """The scan's report of the line near (top, bottom): confidence 1 with its line sum."""
    t, b, score = search_line(m, top, bottom, 4.0, 1.0)
    return RowDetection.from_points(t, 0.0, b, H - 1.0, confidence=1.0, line_score=score)


def follow(tracker: RowTracker, m: np.ndarray, x: float, frames: int) -> None:
    for _ in range(frames):
        out = tracker.update(m, row_at(m, x, x))
        assert out.valid and out.tracked


def test_the_followed_row_is_weaker_than_the_neighbour():
    m = field(256.0)
    own = search_line(m, 256.0, 256.0, 4.0, 1.0)[2]
    assert own < TrackParams().min_score_ratio * row_at(m, 150.0, 40.0).line_score


def test_an_established_central_track_keeps_its_gappy_row_beside_a_dense_neighbour():
    tracker, m = RowTracker(), field(256.0)
    follow(tracker, m, 256.0, TrackParams().hold_after)
    out = tracker.update(m, row_at(m, 150.0, 40.0))   # one frame: the scan took the neighbour
    assert out.valid and out.tracked and abs(out.bottom_x - 256) < 6
    assert abs(out.raw_bottom_x - 40) < 6             # the frame's own scan stays in raw_*
    again = tracker.update(m, row_at(m, 256.0, 256.0))
    assert again.valid and abs(again.bottom_x - 256) < 6


@pytest.mark.parametrize("frames", [1, TrackParams().hold_after - 1])
def test_a_young_track_moves_to_the_frames_row_as_before(frames):
    tracker, m = RowTracker(), field(256.0)
    follow(tracker, m, 256.0, frames)
    out = tracker.update(m, row_at(m, 150.0, 40.0))
    assert out.valid and abs(out.bottom_x - 40) < 6   # switch_after 1: the track moved


def refound_frame(tracker: RowTracker, m: np.ndarray) -> None:
    """A frame whose scan found no row: the tracker's re-search keeps the track (re-found)."""
    out = tracker.update(m, RowDetection.invalid())
    assert out.valid and out.tracked


def test_re_found_frames_keep_an_established_track_established():
    # the followed row in the robot's shadow: the scan misses it for frames on end, the re-search
    # finds it each time; then the scan takes a dense neighbour: the track stays
    tracker, m = RowTracker(), field(256.0)
    follow(tracker, m, 256.0, TrackParams().hold_after)
    for _ in range(20):
        refound_frame(tracker, m)
    out = tracker.update(m, row_at(m, 150.0, 40.0))
    assert out.valid and abs(out.bottom_x - 256) < 6


def test_a_re_found_frame_restarts_a_young_tracks_count():
    tracker, m = RowTracker(), field(256.0)
    follow(tracker, m, 256.0, TrackParams().hold_after - 1)
    refound_frame(tracker, m)      # not yet established: the count starts again
    follow(tracker, m, 256.0, TrackParams().hold_after - 1)
    out = tracker.update(m, row_at(m, 150.0, 40.0))
    assert abs(out.bottom_x - 40) < 6


def test_a_lost_frame_ends_the_established_state():
    tracker, m = RowTracker(), field(256.0)
    follow(tracker, m, 256.0, 3 * TrackParams().hold_after)
    empty = np.zeros((H, H), np.float32)          # nothing near the track, no row elsewhere
    assert not tracker.update(empty, RowDetection.invalid()).valid
    follow(tracker, m, 256.0, TrackParams().hold_after - 1)
    out = tracker.update(m, row_at(m, 150.0, 40.0))
    assert abs(out.bottom_x - 40) < 6


def test_a_track_farther_from_the_centre_than_the_frames_row_moves():
    # the followed gappy row at 420 (off-centre), a dense upright row at the centre
    m = field(420.0, neighbour=((256, 0), (256, H - 1)))
    assert (search_line(m, 420.0, 420.0, 4.0, 1.0)[2]
            < TrackParams().min_score_ratio * row_at(m, 256.0, 256.0).line_score)
    tracker = RowTracker()
    follow(tracker, m, 420.0, 3 * TrackParams().hold_after)
    out = tracker.update(m, row_at(m, 256.0, 256.0))
    assert out.valid and abs(out.bottom_x - 256) < 6


def test_hold_after_zero_is_the_old_rule():
    tracker, m = RowTracker(TrackParams(hold_after=0)), field(256.0)
    follow(tracker, m, 256.0, 50)
    out = tracker.update(m, row_at(m, 150.0, 40.0))
    assert abs(out.bottom_x - 40) < 6


def test_the_track_still_moves_when_the_followed_row_is_gone():
    tracker, m = RowTracker(), field(256.0)
    follow(tracker, m, 256.0, 3 * TrackParams().hold_after)
    gone = np.zeros((H, H), np.float32)
    cv2.line(gone, (150, 0), (40, H - 1), 1.0, 8)   # only the neighbour is left in view
    gone = cv2.GaussianBlur(gone, (0, 0), 1.5)
    out = tracker.update(gone, row_at(gone, 150.0, 40.0))
    assert out.valid and abs(out.bottom_x - 40) < 6
