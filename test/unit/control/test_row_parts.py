"""The state machine's parts on their own: the row-jump guard, the acquisition turn-in and the
followed row's memory for the line exit (each also covered through the machine elsewhere)."""

from __future__ import annotations

import math

import pytest

from croprow_ros1.control import CameraIntrinsics, CameraMounting, ExitParams, RobotLimits
from croprow_ros1.control.row_jump import RowJumpGuard
from croprow_ros1.control.row_memory import FollowedRowMemory
from croprow_ros1.control.turn_in import TURN_IN_TOLERANCE_DEG, AcquisitionTurnIn
from croprow_ros1.perception.detection import RowDetection

MOUNT, CAM = CameraMounting(), CameraIntrinsics.d435i_640x480()


# -- RowJumpGuard -------------------------------------------------------------------------------

def test_the_guard_rejects_a_farther_row_only_once_armed():
    g = RowJumpGuard()
    assert g.problem(0.5, 0.0, 0.2, 1.0) == ""          # no followed row yet
    g.follow(0.02, 10.0)
    g.follow(0.03, 10.5)                               # since stays at the first good row
    assert g.since == 10.0 and g.reference == 0.03
    assert g.problem(0.5, 10.9, 0.2, 1.0) == ""          # within row_jump_after
    why = g.problem(0.5, 11.0, 0.2, 1.0)
    assert "0.47 m from the followed one" in why and "another row" in why
    assert g.problem(-0.45, 11.0, 0.2, 1.0) != ""        # either side
    assert g.problem(0.2, 11.0, 0.2, 1.0) == ""          # 0.17 m: the same row
    assert g.problem(0.5, 11.0, 0.0, 1.0) == ""          # off
    assert g.problem(None, 11.0, 0.2, 1.0) == ""         # a row off the ground


def test_a_row_nearer_base_link_passes_and_clear_forgets_the_row():
    g = RowJumpGuard()
    g.follow(0.45, 0.0)                    # converged onto the neighbour first
    assert g.problem(0.01, 5.0, 0.2, 1.0) == ""   # the row under the robot
    g.clear()
    assert g.reference is None and g.since == math.inf
    g.follow(0.45, 7.0)
    assert g.since == 7.0 and g.problem(0.9, 7.5, 0.2, 1.0) == ""


# -- AcquisitionTurnIn --------------------------------------------------------------------------

def test_the_turn_in_aims_parallel_to_the_row_bounded_from_its_origin():
    t, lim = AcquisitionTurnIn(), math.radians(30.0)
    t.aim(0.2, 0.1, lim)                   # origin 0.2, the row 0.1 rad to the left
    assert t.origin == pytest.approx(0.2) and t.target == pytest.approx(0.3)
    t.aim(0.5, 0.4, lim)                   # the robot turned; the row reads 0.7 from origin
    assert t.target == pytest.approx(0.2 + lim)
    t.aim(0.1, -1.0, lim)
    assert t.target == pytest.approx(0.2 - lim)
    t.end()
    assert t.target is None and t.origin == pytest.approx(0.2)   # the bound stays
    t.forget()
    assert t.origin is None


def test_the_turn_in_follows_an_odometry_jump_and_forgets_on_stale_odometry():
    t = AcquisitionTurnIn()
    t.aim(0.0, 0.2, 1.0)
    t.rebase(0.01, 0.0, 0.05, 0.2, 2.0)    # a turn the robot can make: nothing moves
    assert (t.origin, t.target) == (pytest.approx(0.0), pytest.approx(0.2))
    t.rebase(1.5, 0.0, 0.05, 0.2, 2.0)     # the odom frame jumped by 1.5 rad
    assert (t.origin, t.target) == (pytest.approx(1.5), pytest.approx(1.7))
    t.rebase(1.5, 1.5, 0.5, 0.2, 2.0)      # odometry 0.5 s old: the frames cannot be related
    assert t.origin is None and t.target is None


def test_the_turn_in_command_turns_on_the_spot_towards_the_target():
    t, lim = AcquisitionTurnIn(), RobotLimits()
    assert t.command(0.0, 2.0, 0.3, lim) == (0.0, 0.0)              # no target
    t.aim(0.0, 0.4, 1.0)
    cmd = t.command(0.0, 2.0, 0.3, lim)
    assert cmd.v == 0.0 and cmd.omega == pytest.approx(0.3)          # clamped
    assert t.command(0.35, 2.0, 0.3, lim).omega == pytest.approx(0.1)
    assert t.command(0.6, 2.0, 0.3, lim).omega < 0.0                 # past it: back
    near = 0.4 - math.radians(0.9 * TURN_IN_TOLERANCE_DEG)
    assert t.command(near, 2.0, 0.3, lim) == (0.0, 0.0)


# -- FollowedRowMemory --------------------------------------------------------------------------

def centred() -> RowDetection:
    return RowDetection.from_points(CAM.cx, 0.0, CAM.cx, 511.0, confidence=0.9)


def drive(memory: FollowedRowMemory, ep: ExitParams, y: float, heading: float, metres: float):
    """The robot drives ``metres`` along odometry x at ``y``, yawed ``heading``, seeing a row
    centred in every frame (the row under base_link, along its heading)."""
    for i in range(int(metres / 0.05) + 1):
        memory.keep(centred(), (0.05 * i, y, heading), ep, MOUNT, CAM)


def test_the_memory_keeps_the_rows_of_the_last_window_in_metres():
    ep, m = ExitParams(mode="line"), FollowedRowMemory()
    drive(m, ep, 0.0, 0.0, 20.0)
    xs = [q[0] for q, _ in m]
    window = max(ep.line_curve_distance, ep.line_distance)
    assert xs[-1] == pytest.approx(20.0) and xs[-1] - xs[0] <= window + 1e-9
    assert xs[-1] - xs[0] > window - 0.1
    for _, seg in m:                       # a centred row lies ahead on the robot's line
        (x0, y0), (x1, y1) = seg
        assert abs(y0) < 1e-6 and abs(y1) < 1e-6 and x1 > x0
    m.clear()
    assert len(m) == 0


def test_the_memory_fits_the_row_line_and_doubts_one_far_from_the_robot():
    ep, m = ExitParams(mode="line"), FollowedRowMemory()
    drive(m, ep, 0.03, 0.0, 4.0)           # a row on y = 0.03 m, followed 4 m
    line, why = m.fit((4.0, 0.0, 0.0), ep)
    assert why == "" and line is not None and line.curvature == 0.0
    _, e, herr = line.offset(4.0, 0.0, 0.0)
    assert e == pytest.approx(-0.03, abs=1e-6) and herr == pytest.approx(0.0, abs=1e-6)
    line, why = m.fit((4.0, 0.03 - 1.2 * ep.line_max_offset, 0.0), ep)
    assert line is None and "row line doubtful" in why
    line, why = FollowedRowMemory().fit((0.0, 0.0, 0.0), ep)
    assert line is None and "no row line: 0 good rows" in why


def test_the_window_and_the_fit_hold_on_a_row_at_any_direction_in_odom():
    """A row 30 deg to the odometry x axis: the window is metres along the path (x and y), the
    fitted line runs along the row and its point lies level with the robot."""
    ep, m = ExitParams(mode="line"), FollowedRowMemory()
    yaw = math.radians(30.0)
    c, s = math.cos(yaw), math.sin(yaw)
    for i in range(int(20.0 / 0.05) + 1):
        m.keep(centred(), (0.05 * i * c, 0.05 * i * s, yaw), ep, MOUNT, CAM)
    window = max(ep.line_curve_distance, ep.line_distance)
    first = next(iter(m))[0]
    assert 20.0 - math.hypot(first[0], first[1]) == pytest.approx(window, abs=0.06)
    robot = (4.0 * c, 4.0 * s, yaw)      # 4 m along it, as far as the rows go
    short = FollowedRowMemory()
    for i in range(int(4.0 / 0.05) + 1):
        short.keep(centred(), (0.05 * i * c, 0.05 * i * s, yaw), ep, MOUNT, CAM)
    line, why = short.fit(robot, ep)
    assert why == "" and line.heading == pytest.approx(yaw, abs=1e-6)
    assert line.x == pytest.approx(robot[0], abs=1e-6)
    assert line.y == pytest.approx(robot[1], abs=1e-6)
    near = short.followed(robot, 1.0, ep.line_row_jump)
    assert 0 < len(near) < len(short)    # within 1 m of the robot by x and y
    assert len(near) == pytest.approx(1.0 / 0.05 + 1, abs=1)


def bend_seen(memory: FollowedRowMemory, radius: float, agreement: float, metres: float = 5.0):
    """A row bending on ``radius`` (lateral x^2 / 2R), followed ``metres``: each frame's ground
    segment starts on the row, its direction turns with the row by ``agreement`` of the bend
    (sparse plants: few in view, the view's line turns less, or the other way). The segments go
    into the memory as they are: ``keep`` derives them from detections, whose ground directions
    follow the row."""
    for i in range(int(metres / 0.05) + 1):
        x = 0.05 * i
        near, turn = (x, x * x / (2.0 * radius)), agreement * x / radius
        far = (x + 0.5 * math.cos(turn), near[1] + 0.5 * math.sin(turn))
        memory._hist.append(((x, near[1], math.atan(x / radius)), (near, far)))


def test_a_short_span_bends_where_the_rows_directions_turn_with_it_even_partly():
    """Rows spanning line_bend_min_span..line_curve_span (a 6 m row): the parabola's bend is
    followed when the rows' own directions turn the same way, by as little as a sparse row's
    0.25-0.75 of it; turning the other way, the line is the parabola's tangent at the robot,
    not the chord through line_distance, which lags the bend by half its length."""
    ep, radius = ExitParams(mode="line"), -30.0
    robot = (5.0, 25.0 / (2.0 * radius), math.atan(5.0 / radius))
    m = FollowedRowMemory()
    bend_seen(m, radius, 0.3)
    line, why = m.fit(robot, ep)
    assert why == "" and line.curvature == pytest.approx(1.0 / radius, rel=0.15)
    m = FollowedRowMemory()
    bend_seen(m, radius, -0.3)
    line, why = m.fit(robot, ep)
    assert why == "" and line.curvature == 0.0
    assert math.degrees(abs(line.heading - robot[2])) < 1.5   # 1.0 deg: the turned far points
    chord, _ = m.fit(robot, ExitParams(mode="line", line_bend_min_span=50.0))
    assert math.degrees(abs(chord.heading - robot[2])) > 4.0  # 4.9 deg
