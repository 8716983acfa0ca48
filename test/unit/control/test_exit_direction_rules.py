"""control/exit.py's ``direction_curvature`` against its docstring: the least-squares slope of
the segments' directions over their near points' distance along the line; degenerate or
non-finite segments anywhere in the list are skipped (not the end of the list); three segments
and a 0.5 m spread are enough, a 1 m spread too; the line's heading is subtracted."""

from __future__ import annotations

import math

import numpy as np
import pytest

from croprow_ros1.control.exit import RowLine, direction_curvature


def segs_with_directions(along, angles, line: RowLine, seg_len: float = 0.5):
    """A segment at each distance ``along`` the line, turned ``angles`` [rad] from it."""
    ux, uy = math.cos(line.heading), math.sin(line.heading)
    out = []
    for s, a in zip(along, angles):
        x0, y0 = line.x + s * ux, line.y + s * uy
        h = line.heading + a
        out.append(((x0, y0), (x0 + seg_len * math.cos(h), y0 + seg_len * math.sin(h))))
    return out


def slope(s, d):
    s, d = np.asarray(s, float), np.asarray(d, float)
    return float(((s - s.mean()) * (d - d.mean())).sum() / ((s - s.mean()) ** 2).sum())


@pytest.mark.parametrize('heading', [0.0, 1.2, -2.8])
def test_the_slope_of_the_directions_along_a_rotated_line(heading):
    line = RowLine(2.0, -1.0, heading)
    along = [0.0, 0.4, 1.1, 1.5, 2.6]
    angles = [0.00, 0.03, 0.02, 0.09, 0.12]
    got = direction_curvature(segs_with_directions(along, angles, line), line)
    assert got == pytest.approx(slope(along, angles), rel=1e-9)


def test_degenerate_and_non_finite_segments_are_skipped_wherever_they_are():
    line = RowLine(0.0, 0.0, 0.3)
    along, angles = [0.0, 0.6, 1.2, 1.8], [0.0, 0.02, 0.05, 0.05]
    good = segs_with_directions(along, angles, line)
    want = slope(along, angles)
    point = ((0.9, 0.3), (0.9, 0.3))                   # no direction
    nan = ((math.nan, 0.0), (1.0, 0.0))
    for bad in (point, nan):
        mixed = [*good[:1], bad, *good[1:]]
        assert direction_curvature(mixed, line) == pytest.approx(want, rel=1e-9)


def test_three_segments_over_half_a_metre_or_one_metre_are_enough():
    line = RowLine(0.0, 0.0, 0.0)
    for along in ([0.0, 0.3, 0.6], [0.0, 0.5, 1.0]):
        angles = [0.0, 0.01, 0.03]
        got = direction_curvature(segs_with_directions(along, angles, line), line)
        assert got == pytest.approx(slope(along, angles), rel=1e-9) and got > 0.0
    assert direction_curvature(segs_with_directions([0.0, 0.2, 0.45], [0.0, 0.1, 0.2], line),
                               line) == 0.0          # a 0.45 m spread is too short


def test_the_lines_heading_is_the_reference_of_the_directions():
    # segments all parallel to the line give 0 at any heading (no turn of the row)
    for heading in (0.0, 2.0, -3.0):
        line = RowLine(1.0, 1.0, heading)
        segs = segs_with_directions([0.0, 1.0, 2.0, 3.0], [0.0] * 4, line)
        assert direction_curvature(segs, line) == pytest.approx(0.0, abs=1e-12)
    # rows turning left by 0.05 rad per metre along a line heading near +-pi (wrap)
    line = RowLine(0.0, 0.0, math.pi - 0.02)
    segs = segs_with_directions([0.0, 1.0, 2.0, 3.0], [0.0, 0.05, 0.10, 0.15], line)
    assert direction_curvature(segs, line) == pytest.approx(0.05, rel=1e-9)
