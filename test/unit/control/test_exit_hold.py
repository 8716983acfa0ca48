"""Heading-hold exit: omega steers the odometry yaw back to the row heading held at the exit's
start; stale odometry stops the robot; without odometry the paper's exit runs."""

import math

import pytest

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.exit import HeadingHoldExit, circular_mean
from croprow_ros1.perception.detection import RowDetection


def test_hold_law_and_clamps():
    ex = HeadingHoldExit(0.5, 0.1, ExitParams(heading_gain=2.0, hold_max_omega=0.5))
    assert ex.command(0.0, 0.1) == Twist(0.5, 0.0)
    assert ex.command(0.0, 0.0).omega == pytest.approx(0.2)
    assert ex.command(0.0, -1.0).omega == pytest.approx(0.5)  # clamped
    assert ex.command(0.0, None) == Twist(0.0, 0.0)
    assert ex.command(0.0, math.nan) == Twist(0.0, 0.0)
    assert ex.command(25.0, 0.1) == Twist(0.0, 0.0)  # past T_e
    # the shortest way round
    ex2 = HeadingHoldExit(0.5, math.pi - 0.05, ExitParams())
    assert ex2.command(0.0, -math.pi + 0.05).omega < 0


def test_circular_mean_wraps():
    assert circular_mean([math.pi - 0.1, -math.pi + 0.1]) == pytest.approx(math.pi, abs=1e-9) or \
        circular_mean([math.pi - 0.1, -math.pi + 0.1]) == pytest.approx(-math.pi, abs=1e-9)
    assert math.isnan(circular_mean([]))


@pytest.mark.parametrize("mode", ["hold", "decay"])
def test_state_machine_holds_heading_with_odometry(mode):
    p = StateMachineParams(rate_hz=20.0, exit_confirm_frames=1, exit=ExitParams(mode=mode))
    sm = RowStateMachine(p, controller=lambda det: Twist(0.5, 0.3))  # a noisy last omega
    det = RowDetection.from_points(256.0, 0.0, 256.0, 511.0, confidence=1.0)
    t = 0.0
    for _ in range(40):  # following, odometry yaw around 0.2 rad
        sm.on_odom(t, 0.0, t, yaw=0.2)
        sm.on_row(det, t)
        sm.command(t)
        t += 0.05
    assert sm.state == RowState.FOLLOWING
    eor = RowDetection.from_points(256.0, 204.8, 256.0, 511.0, confidence=1.0, shifts=2)
    eor.eor_detected, eor.eor_filtered = True, 250.0
    sm.on_odom(t, 0.0, t, yaw=0.2)
    sm.on_row(eor, t)
    assert sm.state == RowState.EXITING
    sm.on_odom(t, 0.0, t, yaw=0.25)
    cmd = sm.command(t)
    if mode == "hold":
        assert cmd.v == pytest.approx(0.5) and cmd.omega == pytest.approx(2.0 * -0.05)
        assert sm.exit_start_command == Twist(0.5, 0.0)  # the hold exit does not replay omega
        # odometry goes stale: zero twist
        assert sm.command(t + 0.6) == Twist(0.0, 0.0)
    else:
        assert cmd.omega == pytest.approx(0.3, rel=0.01)
        assert tuple(sm.exit_start_command) == pytest.approx((0.5, 0.3))


def test_without_odometry_the_paper_exit_runs():
    sm = RowStateMachine(StateMachineParams(rate_hz=20.0, exit_confirm_frames=1),
                         controller=lambda det: Twist(0.5, 0.2))
    det = RowDetection.from_points(256.0, 0.0, 256.0, 511.0, confidence=1.0)
    t = 0.0
    for _ in range(10):
        sm.on_row(det, t)
        t += 0.05
    eor = RowDetection.from_points(256.0, 204.8, 256.0, 511.0, confidence=1.0, shifts=2)
    eor.eor_detected, eor.eor_filtered = True, 250.0
    sm.on_row(eor, t)
    assert sm.state == RowState.EXITING
    assert sm.command(t).omega == pytest.approx(0.2, rel=0.01)


def test_bad_exit_params():
    with pytest.raises(ValueError):
        ExitParams(mode="spin")
    with pytest.raises(ValueError):
        ExitParams(heading_gain=0.0)


def test_hold_exit_defaults_and_its_end():
    ex = HeadingHoldExit(0.4, 0.0)  # default ExitParams and limits
    T = ExitParams().duration
    assert ex.command(0.0, 0.05).v == pytest.approx(0.4) and ex.command(0.0, 0.05).omega < 0.0
    assert not ex.done(T - 1e-6) and ex.done(T) and ex.done(math.nan)
    assert ex.command(T, 0.0) == Twist(0.0, 0.0)
    assert tuple(HeadingHoldExit(0.4, math.nan).command(0.0, 0.0)) == (0.0, 0.0)  # no row yaw

