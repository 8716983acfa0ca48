"""The state machine's rules for a bent row at the exit (control/state_machine.py, the line exit
on a bend): the odometry path's curvature that must agree with the fitted bend, over the last
metres only, in any frame and across the yaw's wrap."""

import math

import numpy as np
import pytest

from croprow_ros1.control.state_machine import _path_curvature


def arc_poses(k, length, step=0.05, start=(0.0, 0.0, 0.0)):
    """(x, y, yaw) samples every ``step`` m along an arc of curvature k (0: straight)."""
    x0, y0, h0 = start
    out = []
    for s in np.arange(0.0, length + 1e-9, step):
        h = h0 + k * s
        if k == 0.0:
            out.append((x0 + s * math.cos(h0), y0 + s * math.sin(h0), h0))
        else:
            out.append((x0 + (math.sin(h) - math.sin(h0)) / k,
                        y0 - (math.cos(h) - math.cos(h0)) / k, h))
    return out


@pytest.mark.parametrize("k", [1 / 25.0, -1 / 25.0, 1 / 8.0, 0.0])
@pytest.mark.parametrize("start", [(0.0, 0.0, 0.0), (4.0, -3.0, 2.9), (-1.0, 7.0, -3.0)])
def test_path_curvature_of_an_arc(k, start):
    # 2.9 and -3.0 rad: the yaw crosses +-pi on the way (unwrapped)
    assert _path_curvature(arc_poses(k, 5.0, start=start), 3.0) == pytest.approx(k, abs=1e-6)


def test_path_curvature_over_the_last_metres_only():
    # 4 m straight, then 3 m on a bend of 10 m radius: the last 3 m are the bend's
    straight = arc_poses(0.0, 4.0)
    x, y, h = straight[-1]
    bend = arc_poses(0.1, 3.0, start=(x, y, h))[1:]
    assert _path_curvature(straight + bend, 3.0) == pytest.approx(0.1, abs=0.005)
    # over 7 m the straight part dilutes it (the slope of yaw over the whole path)
    assert 0.0 < _path_curvature(straight + bend, 7.0) < 0.08
    # and the reverse: the bend first, the last 3 m straight
    x, y, h = bend[-1]
    after = arc_poses(0.0, 3.0, start=(x, y, h))[1:]
    assert _path_curvature(bend + after, 3.0) == pytest.approx(0.0, abs=0.005)


def test_path_curvature_of_too_little_path_is_zero():
    k = 0.2
    assert _path_curvature(arc_poses(k, 0.1)[:2], 3.0) == 0.0      # two samples
    assert _path_curvature(arc_poses(k, 1.4), 3.0) == 0.0          # < half the distance
    assert _path_curvature(arc_poses(k, 1.6), 3.0) == pytest.approx(k, abs=1e-6)  # > half
    # standing still (every sample at one place, the yaw turning): no path, no bend
    spin = [(1.0, 1.0, 0.01 * i) for i in range(50)]
    assert _path_curvature(spin, 3.0) == 0.0
    # many samples, but within the last metres only two of them (1 m steps)
    sparse = arc_poses(k, 4.0, step=1.0)
    assert _path_curvature(sparse, 1.0) == 0.0
