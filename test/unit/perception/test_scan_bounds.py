"""The triangle scan's parts at their documented bounds, which survivors of the partial mutation
run of bc5d502's scan.py (docs/testing.md, fifth pass) showed untested: anchor peaks at the
floor (">= floor") and at the first sample, and the refit's band of +-ceil(half_width) px
around the scanned row on both sides."""

import math

import numpy as np
import pytest

from croprow_ros1.perception import scan as sc

H = sc.SCAN_SIZE


def test_a_peak_at_the_floor_is_a_peak():
    v = np.zeros(100)
    v[20], v[40] = 9.0, 4.0
    assert sc._peaks(v, 3, 10, 4.0) == [20.0, 40.0]
    assert sc._peaks(v, 3, 10, 4.5) == [20.0]           # below the floor


def test_a_plateau_at_the_first_sample_keeps_its_centre():
    v = np.zeros(100)
    v[0:3] = 9.0                                        # samples 0..2: centre 1
    assert sc._peaks(v, 1, 5, 1.0) == [1.0]


def vertical_lines(xs, weight=1.0):
    m = np.zeros((H, H), np.float32)
    for x in xs:
        m[:, x] = weight
    return m


@pytest.mark.parametrize("half_width", [2.0, 3.5])
def test_the_refit_band_reaches_ceil_half_width_on_both_sides(half_width):
    r = math.ceil(half_width)
    # the row at x = 200 and one line at each edge of the band: symmetric, the refit stays
    m = vertical_lines([200, 200 - r, 200 + r])
    ax, bx = sc._refine(m, 200.0, 200.0, half_width)
    assert (ax, bx) == pytest.approx((200.0, 200.0), abs=1e-6)
    # a line one pixel beyond the band's right edge is not the row's: the refit stays
    m = vertical_lines([200, 200 - r, 200 + r, 200 + r + 1])
    assert sc._refine(m, 200.0, 200.0, half_width) == pytest.approx((200.0, 200.0), abs=1e-6)
    # without the left edge's line, the right edge's pulls the refit right by r / 2
    m = vertical_lines([200, 200 + r])
    ax, bx = sc._refine(m, 200.0, 200.0, half_width)
    assert ax == pytest.approx(200.0 + r / 2.0, abs=1e-6) and bx == pytest.approx(ax, abs=1e-6)
