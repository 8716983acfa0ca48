"""Anchor peaks (``anchor_peaks`` > 1): a second peak exactly ``peak_min_distance`` from the
first is its own peak, not the first one again (its centring window reaches back to the first,
which is higher; before the fix the first peak was reported twice and the second lost)."""

import numpy as np

from croprow_ros1.perception import scan as sc
from croprow_ros1.perception.scan import ScanParams, triangle_scan

H = sc.SCAN_SIZE


def test_a_peak_exactly_min_distance_away_is_reported_once_each():
    v = np.zeros(100)
    v[30], v[40] = 9.0, 5.0
    assert sc._peaks(v, 3, 10, 1.0) == [30.0, 40.0]
    v[41] = 5.0                                   # a 2-sample plateau: its own centre
    assert sc._peaks(v, 3, 10, 1.0) == [30.0, 40.5]


def test_a_peak_on_the_flank_of_a_chosen_one_keeps_its_own_place():
    v = np.zeros(100)
    v[30], v[38], v[45] = 9.0, 6.0, 4.0           # 38 within 10 of 30: skipped; 45 reported
    assert sc._peaks(v, 3, 10, 1.0) == [30.0, 45.0]


def test_two_rows_min_distance_apart_are_both_anchor_candidates():
    """In the scan: the weaker row exactly min_distance away is tried, and wins when its line is
    the more central one (the anchor peaks' reason to exist)."""
    p = ScanParams(anchor_threshold=10.0, anchor_peaks=2, mask_level=0)
    m = np.zeros((H, H), np.float32)
    x_central = 256
    x_strong = x_central - p.peak_min_distance      # exactly min_distance left of it
    m[:, x_strong - 1:x_strong + 2] = 1.0          # strongest, off centre
    m[:, x_central - 1:x_central + 2] = 0.9        # weaker, central
    det = triangle_scan(m, p)
    assert det.valid
    assert det.anchor_x == x_central and det.bottom_x == x_central
