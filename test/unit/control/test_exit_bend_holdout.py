"""The line exit's bend must also show in the rows seen before the robot's last metre
(row_memory.BEND_HOLDOUT_M): a bend that only the row-end zone's rows make (the network following
the last plants or drawing the row on past its end) is theirs, not the row's; a row's own bend
shows over its length and is kept."""

from __future__ import annotations

import math

import pytest

from croprow_ros1.control import ExitParams
from croprow_ros1.control import row_memory as rm


def memory(lateral_at, length: float = 5.0, step: float = 0.05, seg: float = 0.5, path=None):
    """The memory of a robot driving x = 0..length on ``path(x)`` -> (y, yaw) (odometry exact;
    default y = 0, yaw 0) that saw, from each position x, a ground segment of the row starting
    1.1 m ahead whose lateral offsets ``lateral_at(x_robot, x_ground)`` gives (the row as that
    frame read it)."""
    path = path or (lambda x: (0.0, 0.0))
    m = rm.FollowedRowMemory()
    n = round(length / step)
    for i in range(n + 1):
        x = i * step
        x0, x1 = x + 1.1, x + 1.1 + seg
        m._hist.append(((x, *path(x)), ((x0, lateral_at(x, x0)), (x1, lateral_at(x, x1)))))
    x = n * step
    return m, (x, *path(x))


EP = ExitParams()


@pytest.mark.parametrize("radius", [25.0, -40.0, 60.0])
def test_a_rows_own_bend_shows_in_the_older_rows_and_is_followed(radius):
    # the row bends along its whole length: y = x^2 / (2 R), every frame reads it right
    # (the robot on it: y = x^2 / (2 R), yaw = atan(x / R))
    mem, pose = memory(lambda xr, xg: xg * xg / (2.0 * radius),
                       path=lambda x: (x * x / (2.0 * radius), math.atan(x / radius)))
    line, why = mem.fit(pose, EP)
    assert line is not None and why == ""
    assert line.curvature == pytest.approx(1.0 / radius, rel=0.15)


def test_a_bend_only_the_last_metres_rows_make_is_dropped_for_the_tangent():
    # a straight row (y = 0) read right until the robot's last metre, whose frames read the row
    # bending away ahead (the row-end zone's rows: up to 6 cm off 1.1-1.6 m ahead)
    def lat(xr, xg):
        late = max(0.0, xr - 4.0)  # the robot's last metre of 5
        return 0.12 * late * (xg - xr - 1.1 + 0.5)

    mem, pose = memory(lat)
    segs = mem.followed(pose, rm.line_window(EP), EP.line_row_jump)
    curve = rm.fit_row_curve(segs)
    kappa = curve.point(curve.along(pose[0], pose[1]))[3]
    assert abs(kappa) * EP.line_max_radius >= 1.0   # the whole window reads a bend
    assert rm.direction_curvature(segs, curve.line) * kappa > 0  # and the rows turn with it
    line, _ = mem.fit(pose, EP)
    assert line is not None and line.curvature == 0.0  # not the row's: straight on
    # and without the hold-out rule the bend would be followed (the rule decides here)
    assert mem._bend_held(pose, EP, None, kappa) is False


def test_too_few_older_rows_say_nothing_the_span_rules_decide():
    # 1.1 m of following: the rows before the last metre span under BEND_HOLDOUT_MIN_SPAN; the
    # hold-out neither confirms nor drops the bend (line_bend_min_span, 3 m, drops it here)
    R = 25.0
    mem, pose = memory(lambda xr, xg: xg * xg / (2.0 * R), length=1.1,
                       path=lambda x: (x * x / (2.0 * R), math.atan(x / R)))
    segs = mem.followed(pose, rm.line_window(EP), EP.line_row_jump)
    curve = rm.fit_row_curve(segs)
    kappa = curve.point(curve.along(pose[0], pose[1]))[3]
    assert math.isfinite(kappa) and mem._bend_held(pose, EP, None, kappa) is True
    assert mem._bend_held(pose, EP, None, -kappa) is True
    assert mem.fit(pose, EP)[0].curvature == 0.0
    # with a shorter line_bend_min_span the bend is followed
    line, _ = mem.fit(pose, ExitParams(line_bend_min_span=0.5))
    assert line.curvature == pytest.approx(1.0 / R, rel=0.3)
