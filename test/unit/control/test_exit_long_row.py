"""Line exit on a long row: the wheel odometry's yaw-rate bias turns a straight row in the
odometry frame (by bias / v per metre), and a straight line through the last metres lags the
row's direction at the robot by half their length; the parabola through the last 12 m has no
lag."""

from __future__ import annotations

import math

import pytest

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.geometry import row_line_pixels
from croprow_ros1.control.params import CameraIntrinsics, CameraMounting
from croprow_ros1.perception.detection import RowDetection

MOUNT = CameraMounting()
CAM = CameraIntrinsics.d435i_640x480()


def seen(pose, **kw):
    """The ideal detection of the row Y = 0 from the true robot ``pose``."""
    ax, ay, bx, by = row_line_pixels(pose, 0.0, MOUNT, CAM, 0.0, CAM.height - 1.0)
    return RowDetection.from_points(ax, ay, bx, by, confidence=1.0, **kw)


def follow_with_bias(length: float, bias: float, params: ExitParams | None = None):
    """Drive along the straight row Y = 0 at 0.5 m/s for ``length`` m, the odometry's yaw
    drifting by ``bias`` [rad/s], then one end-of-row frame. Returns (machine, the true row's
    direction in the odometry frame at the exit's start)."""
    p = StateMachineParams(rate_hz=20.0, exit_confirm_frames=1, exit=params or ExitParams())
    sm = RowStateMachine(p, controller=lambda det: Twist(0.5, 0.0), mounting=MOUNT, camera=CAM)
    t, dt, v = 0.0, 0.05, 0.5
    ox = oy = 0.0
    while v * t < length:
        oyaw = bias * t  # the robot drives along the row (true yaw 0); its odometry turns
        sm.on_odom(ox, oy, t, yaw=oyaw)
        sm.on_row(seen((v * t, 0.0, 0.0)), t)
        sm.command(t)
        ox, oy = ox + v * dt * math.cos(oyaw), oy + v * dt * math.sin(oyaw)
        t += dt
    det = seen((v * t, 0.0, 0.0), shifts=2)
    det.eor_detected, det.eor_filtered = True, 250.0
    sm.on_odom(ox, oy, t, yaw=bias * t)
    sm.on_row(det, t)
    assert sm.state == RowState.EXITING
    return sm, bias * t


@pytest.mark.parametrize("bias", [0.002, -0.003, 0.0])
def test_long_row_line_has_no_lag_behind_the_odometrys_drift(bias):
    sm, psi = follow_with_bias(14.0, bias)
    line = sm.exit_line
    assert line is not None and line.curvature == 0.0  # bias / v: radius >= 167 m, straight
    assert math.degrees(abs(line.heading - psi)) < 0.05
    # the straight line through the last 5 m alone (line_curve_span beyond the row's span)
    # lags: 0.28 deg (bias 0.002 rad/s), 0.42 (0.003)
    chord, psi = follow_with_bias(14.0, bias, ExitParams(line_curve_span=50.0))
    lag = math.degrees(abs(chord.exit_line.heading - psi))
    assert lag > 120.0 * abs(bias) if bias else lag < 0.01


def test_short_row_keeps_the_chord():
    # a 4.5 m row (span under line_curve_span): the straight line through it, as before
    sm, _ = follow_with_bias(4.5, 0.002)
    chord, _ = follow_with_bias(4.5, 0.002, ExitParams(line_curve_span=50.0))
    assert sm.exit_line == chord.exit_line
