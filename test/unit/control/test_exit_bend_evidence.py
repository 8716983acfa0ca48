"""The line exit's bend: the rows seen must turn with the fitted bend (their segments' own
directions), not the robot's path (a robot converging onto a row turns its path)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.exit import RowLine, direction_curvature
from croprow_ros1.control.geometry import row_line_pixels
from croprow_ros1.control.params import CameraIntrinsics, CameraMounting
from croprow_ros1.perception.detection import RowDetection

CAM = CameraIntrinsics.d435i_640x480()
MOUNT = CameraMounting()


def arc_segments(k: float, n: int = 40, step: float = 0.12, seg: float = 0.5, psi: float = 0.3,
                 origin=(1.0, -2.0)):
    """Segments along a row of curvature ``k`` from ``origin`` heading ``psi``: each a tangent
    piece ``seg`` long at arc length i * step."""
    out = []
    for i in range(n):
        s = i * step
        h = psi + k * s
        if k:
            x = origin[0] + (math.sin(h) - math.sin(psi)) / k
            y = origin[1] - (math.cos(h) - math.cos(psi)) / k
        else:
            x, y = origin[0] + s * math.cos(psi), origin[1] + s * math.sin(psi)
        out.append(((x, y), (x + seg * math.cos(h), y + seg * math.sin(h))))
    return out


@pytest.mark.parametrize("k", [-1 / 35.0, 1 / 25.0, 0.0, 1 / 80.0])
def test_the_segments_directions_turn_with_the_row(k):
    segs = arc_segments(k)
    line = RowLine(1.0, -2.0, 0.3)
    assert direction_curvature(segs, line) == pytest.approx(k, abs=1e-3)


def test_a_straight_row_seen_from_a_weaving_robot_does_not_turn():
    rng = np.random.default_rng(3)
    # the same straight row, its segments starting anywhere near it (the robot's path weaves):
    # their directions are the row's
    segs = []
    for i in range(30):
        x, y = 0.15 * i, rng.normal(0.0, 0.02)
        segs.append(((x, y), (x + 0.5, y)))
    assert direction_curvature(segs, RowLine(0.0, 0.0, 0.0)) == pytest.approx(0.0, abs=1e-9)


def test_too_few_or_too_short_gives_no_turn():
    line = RowLine(0.0, 0.0, 0.0)
    assert direction_curvature(arc_segments(0.05, n=2), line) == 0.0
    assert direction_curvature(arc_segments(0.05, n=4, step=0.1), line) == 0.0  # 0.3 m spread
    degenerate = [((0.0, 0.0), (0.0, 0.0)), ((math.nan, 0.0), (1.0, 0.0))] * 5
    assert direction_curvature(degenerate, line) == 0.0


def arc_pose(k: float, s: float, lat: float, dlat: float):
    """World pose on a row of curvature k (origin at 0, heading 0): arc length s, ``lat`` to
    its left, heading ``atan(dlat)`` against it."""
    h = k * s
    x, y = math.sin(h) / k, (1 - math.cos(h)) / k
    return x - lat * math.sin(h), y + lat * math.cos(h), h + math.atan(dlat)


def tangent_detection(pose, k: float, s: float):
    """The bent row as the camera sees it near the robot: its tangent line at s + 1.5 m."""
    st = s + 1.5
    h = k * st
    tx, ty = math.sin(h) / k, (1 - math.cos(h)) / k
    c, sn = math.cos(-h), math.sin(-h)
    dx, dy = pose[0] - tx, pose[1] - ty
    local = (c * dx - sn * dy, sn * dx + c * dy, pose[2] - h)  # the tangent as the x axis
    ax, ay, bx, by = row_line_pixels(local, 0.0, MOUNT, CAM, 0.0, CAM.height - 1.0)
    return RowDetection.from_points(ax, ay, bx, by, confidence=1.0)


def test_a_bent_row_is_followed_on_its_bend_while_the_robot_converges_the_other_way():
    """A row bending right (R 35 m); over the last 3 m before the exit the robot converges onto
    it from its left, so its own path bends less than half the row's (an odometry-path test
    took the row for straight: 12.9 cm off after a 3 m exit); the rows seen turn with the row."""
    k = -1 / 35.0
    sm = RowStateMachine(StateMachineParams(exit=ExitParams(past_end=0.0)),
                         controller=lambda det: Twist(0.5, 0.0), mounting=MOUNT, camera=CAM)
    t, dt, s_exit = 0.0, 0.05, 5.0
    s = 0.0
    while s < s_exit:
        d = s - s_exit
        lat, dlat = (0.01 * d * d, 0.02 * d) if d > -3 else (0.09 - 0.06 * (d + 3), -0.06)
        pose = arc_pose(k, s, lat, dlat)
        sm.on_odom(pose[0], pose[1], t, yaw=pose[2])
        sm.on_row(tangent_detection(pose, k, s), t)
        sm.command(t)
        t += dt
        s += 0.5 * dt
    assert sm.state == RowState.FOLLOWING
    det = tangent_detection(pose, k, s)
    det.shifts, det.eor_detected, det.eor_filtered = 1, True, 250.0
    for _ in range(3):
        sm.on_odom(pose[0], pose[1], t, yaw=pose[2])
        sm.on_row(det, t)
        t += dt
    assert sm.state == RowState.EXITING
    line = sm.exit_line
    assert line.curvature == pytest.approx(k, rel=0.3)
    assert "bend radius" in sm.transitions[-1].reason
