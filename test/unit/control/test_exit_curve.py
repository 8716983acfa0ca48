"""Line exit on a curved row: the row fitted with its bend (a parabola through the ground
segments), followed on its bend up to the row's measured end, then straight on along its tangent
there. A straight line through the last 5 m of a row on a 25 m radius is its chord, 5-6 deg off
the row's direction at its end: the exit used to leave such rows 5 deg / 22 cm off."""

import math

import numpy as np
import pytest

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.exit import RowLine, RowLineExit, fit_row_curve
from croprow_ros1.control.geometry import row_line_pixels
from croprow_ros1.control.kinematics import arc_step
from croprow_ros1.control.params import CameraIntrinsics, CameraMounting
from croprow_ros1.perception.detection import RowDetection

MOUNT = CameraMounting()
CAM = CameraIntrinsics.d435i_640x480()


def arc_point(R, s):
    """(x, y, heading) at arc length s of the circle of signed radius R from (0, 0, 0)."""
    h = s / R
    return R * math.sin(h), R * (1.0 - math.cos(h)), h


def test_fit_row_curve_finds_the_bend():
    rng = np.random.default_rng(1)
    for R in (25.0, -25.0, 10.0):
        segs = []
        for s in np.linspace(0.0, 5.0, 60):
            x0, y0, _ = arc_point(R, s + 1.1)
            x1, y1, _ = arc_point(R, s + 1.6)
            segs.append(((x0 + rng.normal(0, 0.003), y0 + rng.normal(0, 0.003)),
                         (x1 + rng.normal(0, 0.003), y1 + rng.normal(0, 0.003))))
        curve = fit_row_curve(segs)
        x, y, h, kappa = curve.point(curve.along(*arc_point(R, 4.0)[:2]))
        assert kappa == pytest.approx(1.0 / R, rel=0.15)
        xt, yt, ht = arc_point(R, 4.0)
        assert math.hypot(x - xt, y - yt) < 0.01
        assert math.degrees(abs(h - ht)) < 0.5
        # the chord (the straight line) is degrees off the row's direction at its end
        assert math.degrees(abs(curve.line.heading - arc_point(R, 6.6)[2])) > 3.0
    straight = [((s, 0.0), (s + 0.5, 0.0)) for s in np.linspace(0, 3, 20)]
    c = fit_row_curve(straight)
    assert abs(c.point(1.0)[3]) < 1e-6
    assert fit_row_curve(straight[:2]) is None
    assert fit_row_curve([((0.0, 0.0), (0.1, 0.0))] * 5) is None  # spans < 0.5 m


def test_bent_row_line_geometry():
    R = -20.0
    line = RowLine(0.0, 0.0, 0.0, 1.0 / R, 3.0)
    ex, ey, eh = line.end
    assert (ex, ey, eh) == pytest.approx(arc_point(R, 3.0))
    for s in (0.5, 1.5, 2.9):
        x, y, h = arc_point(R, s)
        along, e, herr, k = line.locate(x, y, h)
        assert along == pytest.approx(s, abs=1e-9) and abs(e) < 1e-9 and abs(herr) < 1e-9
        assert k == pytest.approx(1.0 / R)
        # left of the path: + (the centre lies to the right here)
        assert line.offset(x - 0.05 * math.sin(h), y + 0.05 * math.cos(h), h)[1] == \
            pytest.approx(0.05, abs=1e-9)
    # beyond the arc: the tangent at its end, no bend
    x, y = ex + 2.0 * math.cos(eh), ey + 2.0 * math.sin(eh)
    along, e, herr, k = line.locate(x, y, eh)
    assert along == pytest.approx(5.0) and abs(e) < 1e-9 and abs(herr) < 1e-9 and k == 0.0
    # no bend: the straight line
    assert RowLine(0.0, 0.0, 0.0).locate(1.0, 0.2, 0.1) == pytest.approx((1.0, 0.2, 0.1, 0.0))


def test_bent_exit_law_follows_the_arc_then_the_tangent():
    R = 25.0
    ex = RowLineExit(0.5, RowLine(0.0, 0.0, 0.0, 1.0 / R, 1.5), ExitParams())
    assert ex.command(0.0, (0.0, 0.0, 0.0)).omega == pytest.approx(0.5 / R)  # the bend's
    pose, t = (0.0, 0.0, 0.0), 0.0
    while t < 6.0:
        cmd = ex.command(t, pose)
        pose = arc_step(pose, cmd.v, cmd.omega, 0.05)
        t += 0.05
    _, e, herr = RowLine(*RowLine(0.0, 0.0, 0.0, 1.0 / R, 1.5).end).offset(*pose)
    assert abs(e) < 0.005 and math.degrees(abs(herr)) < 0.2
    assert ex.command(1.0, None) == Twist(0.0, 0.0)


def seen_on_arc(pose, R, look=1.3):
    """An ideal near-field detection of the row on the circle of signed radius R through the
    origin (heading 0): its tangent at the row point ``look`` m ahead of base_link."""
    x, y, yaw = pose
    cx, cy = 0.0, R
    px, py = x + look * math.cos(yaw), y + look * math.sin(yaw)
    a = math.atan2(py - cy, px - cx)
    qx, qy = cx + abs(R) * math.cos(a), cy + abs(R) * math.sin(a)
    h = a + (math.pi / 2 if R > 0 else -math.pi / 2)
    # the pose in the frame of that tangent line (the line Y' = 0)
    c, s = math.cos(h), math.sin(h)
    dx, dy = x - qx, y - qy
    local = (c * dx + s * dy, -s * dx + c * dy, yaw - h)
    ax, ay, bx, by = row_line_pixels(local, 0.0, MOUNT, CAM, 0.0, CAM.height - 1.0)
    return RowDetection.from_points(ax, ay, bx, by, confidence=1.0)


def drive_arc(R, row_end=7.0, line_max_radius=100.0, line_bend_min_span=3.0):
    """Follow the row on the circle of radius R (an ideal controller: the bend plus a small
    correction on the true pose), its end of row confirmed 1.5 m before ``row_end`` (arc
    length), the exit on odometry. Returns (machine, final pose against the tangent at the
    row's end: along, lateral, heading)."""
    p = StateMachineParams(rate_hz=20.0, exit_confirm_frames=1,
                           exit=ExitParams(line_max_radius=line_max_radius,
                                           line_bend_min_span=line_bend_min_span))
    state = {}

    def ctrl(det):
        x, y, yaw = state["pose"]
        a = math.atan2(y - R, x)
        ang = a + (math.pi / 2 if R > 0 else -math.pi / 2)
        e = math.copysign(1.0, R) * (abs(R) - math.hypot(x, y - R))
        herr = math.atan2(math.sin(yaw - ang), math.cos(yaw - ang))
        return Twist(0.5, 0.5 / R - 1.0 * e - 1.5 * herr)

    sm = RowStateMachine(p, controller=ctrl, mounting=MOUNT, camera=CAM)
    pose, t, dt = (0.0, 0.0, 0.0), 0.0, 0.05
    while sm.state != RowState.HALTED and t < 40.0:
        state["pose"] = pose
        sm.on_odom(pose[0], pose[1], t, yaw=pose[2])
        s = R * math.atan2(pose[0] / R, (R - pose[1]) / R)  # arc length to the nearest point
        if sm.state == RowState.EXITING:
            sm.on_row(RowDetection.invalid(shifts=3), t)
        elif s < row_end - 1.5:
            sm.on_row(seen_on_arc(pose, R), t)
        else:
            det = seen_on_arc(pose, R)
            det.shifts, det.eor_detected, det.eor_filtered = 2, True, 250.0
            det.eor_raw = 300.0  # the row ends ahead, in view
            sm.on_row(det, t)
        cmd = sm.command(t)
        pose = arc_step(pose, cmd.v, cmd.omega, dt)
        t += dt
    end = RowLine(*arc_point(R, row_end))
    return sm, end.offset(*pose)


@pytest.mark.parametrize("R", [25.0, -25.0])
def test_curved_row_exit_ends_on_the_rows_tangent(R):
    sm, (along, e, herr) = drive_arc(R)
    assert sm.state == RowState.HALTED and along > 0.5
    reason = next(tr.reason for tr in sm.transitions if tr.target == RowState.EXITING)
    assert "bend radius" in reason
    assert sm.exit_line.curvature == pytest.approx(1.0 / R, rel=0.3)
    assert abs(e) < 0.03 and abs(math.degrees(herr)) < 1.0
    # the straight fit (no bend) leaves along the chord, degrees off
    sm0, (_, e0, herr0) = drive_arc(R, line_max_radius=0.0)
    assert sm0.exit_line.curvature == 0.0
    assert abs(math.degrees(herr0)) > 2.0 and abs(e0) > 0.05


def test_rows_spanning_less_than_line_bend_min_span_are_never_bent():
    # a short span (a start mid-row, a short row: the exit confirmed 1.5 m into the row) is
    # straight even on a true bend: over 1.7 m the U-Net's rows bent a straight row to R 19 m
    sm, _ = drive_arc(25.0, row_end=3.0)
    reason = next(tr.reason for tr in sm.transitions if tr.target == RowState.EXITING)
    assert sm.state == RowState.HALTED and sm.exit_line is not None
    assert sm.exit_line.curvature == 0.0 and "bend" not in reason
    sm, _ = drive_arc(25.0, row_end=3.0, line_bend_min_span=1.0)  # the rule is what decides
    assert sm.exit_line.curvature == pytest.approx(1.0 / 25.0, rel=0.3)


def test_bend_the_rows_seen_do_not_turn_with_is_no_bend():
    # the rows' positions bend (R = 60 m: a network's lateral errors growing before a straight
    # row's end) while each row seen points straight ahead, as the robot drives: the segments'
    # own directions do not turn, the exit line is straight (the agreement test was the
    # robot's odometry path until it failed on a robot still converging onto a bent row)
    p = StateMachineParams(rate_hz=20.0, exit_confirm_frames=1)
    sm = RowStateMachine(p, controller=lambda det: Twist(0.5, 0.0), mounting=MOUNT, camera=CAM)

    def seen_shifted(x):
        ax, ay, bx, by = row_line_pixels((x, 0.0, 0.0), x * x / 120.0, MOUNT, CAM, 0.0,
                                         CAM.height - 1.0)
        return RowDetection.from_points(ax, ay, bx, by, confidence=1.0)

    t, x = 0.0, 0.0
    while x < 3.0:
        sm.on_odom(x, 0.0, t, yaw=0.0)
        sm.on_row(seen_shifted(x), t)
        sm.command(t)
        x += 0.025
        t += 0.05
    det = seen_shifted(x)
    det.shifts, det.eor_detected, det.eor_filtered = 2, True, 250.0
    sm.on_odom(x, 0.0, t, yaw=0.0)
    sm.on_row(det, t)
    assert sm.state == RowState.EXITING and sm.exit_line is not None
    assert sm.exit_line.curvature == 0.0 and "bend" not in sm.reason
    assert "tracking the row line" in sm.reason
