"""The state machine's rules for a bent row at the exit (control/state_machine.py, the line exit
on a bend): the bent line in a rotated odometry frame, the turn's row frame on it, the hold's
lag on a bend, the fit over ``line_distance`` of odometry only."""

import math
from types import SimpleNamespace

import pytest
from test_exit_curve import seen_on_arc

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.exit import row_end_ahead, wrap
from croprow_ros1.control.kinematics import arc_step
from croprow_ros1.control.params import CameraIntrinsics, CameraMounting, TurnParams
from croprow_ros1.perception.detection import RowDetection

# -- the line exit on a bent row, in a rotated odometry frame, and the turn's row frame -------

MOUNT = CameraMounting()
CAM = CameraIntrinsics.d435i_640x480()
ODOM = (0.4, -2.0, 0.7)  # the odometry frame's origin and rotation in the world


def to_odom(pose):
    ox, oy, oyaw = ODOM
    c, s = math.cos(oyaw), math.sin(oyaw)
    x, y, yaw = pose
    return ox + c * x - s * y, oy + s * x + c * y, yaw + oyaw


def drive_bend(R, row_end=7.0, rows=2, until=RowState.TURNING, line_distance=5.0,
               eor_omega_window=1.0, eor_raw=300.0):
    """Follow the row on the circle of radius R through the origin (an ideal controller on the
    true pose), the end of row confirmed 1.5 m before ``row_end``, the odometry in the rotated
    frame ODOM. Returns (machine, [true poses])."""
    p = StateMachineParams(rate_hz=20.0, exit_confirm_frames=1, eor_omega_window=eor_omega_window,
                           exit=ExitParams(past_end=0.0, distance=2.0, line_distance=line_distance),
                           turn=TurnParams(rows=rows, headland_depth=4.0))
    state = {}

    def ctrl(det):
        x, y, yaw = state["pose"]
        ang = math.atan2(y - R, x) + (math.pi / 2 if R > 0 else -math.pi / 2)
        e = math.copysign(1.0, R) * (abs(R) - math.hypot(x, y - R))
        return Twist(0.5, 0.5 / R - 1.0 * e - 1.5 * wrap(yaw - ang))

    sm = RowStateMachine(p, controller=ctrl, mounting=MOUNT, camera=CAM)
    pose, t, dt, path = (0.0, 0.0, 0.0), 0.0, 0.05, []
    while sm.state != until and sm.state != RowState.HALTED and t < 40.0:
        state["pose"] = pose
        path.append(pose)
        ox, oy, oyaw = to_odom(pose)
        sm.on_odom(ox, oy, t, yaw=oyaw)
        s = R * math.atan2(pose[0] / R, (R - pose[1]) / R)
        if sm.state == RowState.EXITING:
            sm.on_row(RowDetection.invalid(shifts=3), t)
        else:
            det = seen_on_arc(pose, R)
            if s >= row_end - 1.5:
                det.shifts, det.eor_detected, det.eor_filtered = 2, True, 250.0
                det.eor_raw = eor_raw
            sm.on_row(det, t)
        cmd = sm.command(t)
        pose = arc_step(pose, cmd.v, cmd.omega, dt)
        t += dt
    return sm, path


@pytest.mark.parametrize("R", [15.0, -15.0])
def test_bent_exit_line_and_the_turns_row_frame_in_a_rotated_odometry_frame(R):
    sm, path = drive_bend(R)
    assert sm.state == RowState.TURNING, sm.reason
    line = sm.exit_line
    assert line.curvature == pytest.approx(1.0 / R, rel=0.2) and line.length > 1.0
    # the bent line starts level with the robot at the exit's start, on the row, in its
    # direction there (the odometry frame's)
    start = next(i for i, q in enumerate(path) if R * math.atan2(q[0] / R, (R - q[1]) / R)
                 >= 7.0 - 1.5)
    sx, sy, syaw = to_odom(path[start])
    along, e, herr = line.offset(sx, sy, syaw)
    assert abs(along) < 0.05 and abs(e) < 0.01 and abs(math.degrees(herr)) < 0.5
    # the turn's row frame: the bent line's tangent at its end, in the odometry frame
    ex, ey, eh = line.end
    plan = sm.plan
    assert plan.origin[2] == pytest.approx(eh, abs=1e-9)
    ox, oy, _ = plan.origin
    assert -(ox - ex) * math.sin(eh) + (oy - ey) * math.cos(eh) == pytest.approx(0.0, abs=1e-6)
    # ... level with the robot at the exit's end; the row ends placed by the distance driven
    # along it since the exit's start (2 m): row_end_ahead - 2 m (+ the uncertainty)
    rx, ry, _ = to_odom(path[-1])
    assert (rx - ox) * math.cos(eh) + (ry - oy) * math.sin(eh) == pytest.approx(0.0, abs=0.06)
    tp = sm.params.turn
    assert plan.row_end_x == pytest.approx(tp.row_end_ahead - 2.0 + tp.row_end_uncertainty,
                                           abs=0.08)


@pytest.mark.parametrize("R", [8.0, -8.0])
def test_the_hold_part_of_a_bent_lines_heading_is_taken_where_the_robot_is(R):
    # the hold (the mean yaw over the last second) lags the row's direction on a bend by
    # curvature x v x 1 s / 2 (0.9 deg here); with that added, the blended heading is the
    # row's at the robot (within 0.15 deg; measured 0.08)
    sm, path = drive_bend(R, rows=1, until=RowState.EXITING)
    line = sm.exit_line
    assert line is not None and line.curvature == pytest.approx(1.0 / R, rel=0.2)
    x, y, _ = path[-1]
    true_heading = math.atan2(y - R, x) + math.copysign(math.pi / 2, R) + ODOM[2]
    assert math.degrees(abs(wrap(line.heading - true_heading))) < 0.15


def test_the_line_is_fitted_to_the_rows_within_line_distance_only():
    # a straight row; the rows seen more than 2 m before the exit's start lay 0.3 m to the left
    # (another row's part): fitted to the last 2 m of odometry (any direction in the rotated
    # odometry frame), the line is the row's (the row under the robot, nearer base_link: no
    # row jump, test_row_jump.py)
    from test_exit_line import seen
    p = StateMachineParams(rate_hz=20.0, exit_confirm_frames=1,
                           exit=ExitParams(line_distance=2.0, line_max_offset=1.0))
    sm = RowStateMachine(p, controller=lambda det: Twist(0.5, 0.0), mounting=MOUNT, camera=CAM)
    t, x = 0.0, 0.0
    while x < 6.0:
        ox, oy, oyaw = to_odom((x, 0.0, 0.0))
        sm.on_odom(ox, oy, t, yaw=oyaw)
        sm.on_row(seen((x, 0.0, 0.0), 0.3 if x < 3.9 else 0.0), t)
        sm.command(t)
        x += 0.025
        t += 0.05
    det = seen((x, 0.0, 0.0), shifts=2)
    det.eor_detected, det.eor_filtered = True, 250.0
    ox, oy, oyaw = to_odom((x, 0.0, 0.0))
    sm.on_odom(ox, oy, t, yaw=oyaw)
    sm.on_row(det, t)
    assert sm.state == RowState.EXITING and sm.exit_line is not None, sm.reason
    _, e, herr = sm.exit_line.offset(ox, oy, oyaw)
    assert abs(e) < 0.005 and abs(math.degrees(herr)) < 0.1


@pytest.mark.parametrize("R", [12.0, -12.0])
def test_a_bend_reaches_the_row_end_the_exit_start_saw(R):
    # each good row leaves only line_segment (0.5 m) of ground beyond its bottom point, but the
    # exit's first frame saw the row up to its own end of row: the bend is followed that far
    # (the raw end, never beyond the filtered one), not stopped at the farthest segment point
    # (a camera that sees far starts the exit 3 m before the end: 1 m of the bend's turn lost)
    sm, _ = drive_bend(R, rows=1, until=RowState.EXITING, eor_raw=250.0)
    seen = row_end_ahead(SimpleNamespace(eor_filtered=250.0), MOUNT, CAM)
    line = sm.exit_line
    assert line.curvature == pytest.approx(1.0 / R, rel=0.2)
    assert line.length == pytest.approx(seen, abs=0.02)
    # without a raw end (or a raw one nearer than the segments): the farthest segment point
    near, _ = drive_bend(R, rows=1, until=RowState.EXITING, eor_raw=math.nan)
    assert near.exit_line.length < seen - 0.2
    assert near.exit_line.curvature == pytest.approx(line.curvature, abs=1e-9)
    # a raw end farther than the filtered one (an outlier frame): the filtered end bounds it
    far, _ = drive_bend(R, rows=1, until=RowState.EXITING, eor_raw=220.0)
    assert far.exit_line.length == pytest.approx(seen, abs=0.02)
    assert row_end_ahead(SimpleNamespace(eor_filtered=220.0), MOUNT, CAM) > seen + 0.1
