"""Row tracking with gaps in the followed row: a dense neighbour in one frame's scan does not take
the track (closed loop, 30 % gaps and weeds: the track had moved onto the neighbour and the
robot after it)."""

import cv2
import numpy as np

from croprow_ros1.perception.detection import RowDetection
from croprow_ros1.perception.scan import ScanParams, triangle_scan
from croprow_ros1.perception.tracking import RowTracker, search_line

H = 512


def rows(gappy: bool) -> np.ndarray:
    """The followed row (bottom 256, upright) with every other 64 px missing when ``gappy``, and
    a dense neighbour slanting in from the left (bottom 40, top 150)."""
    m = np.zeros((H, H), np.float32)
    cv2.line(m, (150, 0), (40, H - 1), 1.0, 8)
    if gappy:
        for y0 in range(0, H, 128):
            cv2.line(m, (256, y0), (256, min(H - 1, y0 + 63)), 1.0, 8)
    else:
        cv2.line(m, (256, 0), (256, H - 1), 1.0, 8)
    return cv2.GaussianBlur(m, (0, 0), 1.5)


def neighbour_detection(m: np.ndarray) -> RowDetection:
    """What the scan reported in that frame: the neighbour, at confidence 1 with its line sum."""
    top, bottom, score = search_line(m, 150.0, 40.0, 4.0, 1.0)
    return RowDetection.from_points(top, 0.0, bottom, H - 1.0, confidence=1.0, line_score=score)


def test_a_gappy_followed_row_keeps_its_track_beside_a_dense_neighbour():
    tracker, scan = RowTracker(), ScanParams(refine_px=4)
    m = rows(gappy=True)
    first = triangle_scan(m, scan)
    assert first.valid and abs(first.bottom_x - 256) < 6   # the scan sees the followed row
    assert tracker.update(m, first).valid
    own = search_line(m, 256.0, 256.0, 4.0, 1.0)[2]
    other = neighbour_detection(m)
    # the followed row is weaker than the neighbour: beside it, the old rule (0.6 of the
    # frame row's line sum) would not find it again
    assert own < 0.6 * other.line_score
    out = tracker.update(m, other)
    assert out.valid and out.tracked and abs(out.bottom_x - 256) < 6
    # the next frame's scan sees the followed row again: it still continues the track
    again = tracker.update(m, triangle_scan(m, scan))
    assert again.valid and abs(again.bottom_x - 256) < 6


def test_the_track_still_moves_when_the_followed_row_is_gone():
    tracker = RowTracker()
    m = rows(gappy=True)
    tracker.update(m, triangle_scan(m, ScanParams(refine_px=4)))
    gone = np.zeros((H, H), np.float32)
    cv2.line(gone, (150, 0), (40, H - 1), 1.0, 8)   # only the neighbour is left in view
    gone = cv2.GaussianBlur(gone, (0, 0), 1.5)
    out = tracker.update(gone, neighbour_detection(gone))
    assert out.valid and abs(out.bottom_x - 40) < 6   # switch_after 1: the robot is there now
