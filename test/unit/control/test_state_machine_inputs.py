"""Row-end state machine inputs: update() as the node's tick, odometry (bad samples, travel
along any direction, jumps), the target-row test of the re-acquisition, the exit laws driven
with the machine's own exit parameters and limits, and the bounded transition log."""

import math

import pytest

from croprow_ros1.control import (
    ExitManoeuvre,
    ExitParams,
    RowState,
    RowStateMachine,
    StateMachineParams,
    Twist,
)
from croprow_ros1.control.exit import HeadingHoldExit, RowLineExit
from croprow_ros1.control.params import RobotLimits
from croprow_ros1.perception.detection import RowDetection

DT = 1.0 / 16.0
FOLLOW = Twist(0.5, 0.2)


def good(shifts=0, bottom_x=260.0, top_x=250.0):
    return RowDetection.from_points(top_x, 0.0, bottom_x, 511.0, confidence=0.9, shifts=shifts)


def eor():
    det = good(shifts=2)
    det.eor_detected, det.eor_filtered = True, 250.0
    return det


def machine(**kw):
    return RowStateMachine(StateMachineParams(**kw), controller=lambda det: FOLLOW)


# ---- update(): one tick of the node ---------------------------------------------------------
def test_update_passes_the_stamp_and_runs_the_watchdog_without_a_row():
    sm = machine(max_age=0.25, row_timeout=0.25)
    for k in range(5):                               # stale by stamp: never acquired
        sm.update(good(), 1.0 + k * DT, stamp=1.0 + k * DT - 0.5)
    assert sm.state == RowState.WAITING and sm.last_problem == "stale row (0.50 s old)"
    for k in range(3):
        sm.update(good(), 2.0 + k * DT)
    assert sm.state == RowState.FOLLOWING
    assert sm.update(None, 2.0 + 2 * DT + 0.25) == RowState.FOLLOWING
    assert sm.update(None, 2.0 + 2 * DT + 0.25 + DT) == RowState.SAFE_STOP   # no command()


# ---- odometry ---------------------------------------------------------------------------------
def _exiting(**kw):
    sm = machine(exit_confirm_frames=1, exit=ExitParams(past_end=0.0, distance=2.0, mode="decay"),
                 row_timeout=5.0, **kw)
    t = 0.0
    for det in [good()] * 3 + [good(shifts=1), eor()]:
        sm.on_row(det, t)
        t += DT
    assert sm.state == RowState.EXITING
    return sm, t


def test_exit_distance_counts_travel_in_any_direction_and_no_jumps():
    sm, t = _exiting()
    sm.on_odom(1.0, 1.0, t)
    for k in range(1, 9):                            # 8 steps of 0.125 m along +y: 1 m
        sm.on_odom(1.0, 1.0 + 0.125 * k, t + k * DT)
    assert sm.exit_distance == pytest.approx(1.0)
    t += 8 * DT
    sm.on_odom(1.0, 12.0 + 1e-9, t + DT)             # a jump of just over 10 m: a reset
    assert sm.exit_distance == pytest.approx(1.0)
    sm.on_odom(1.0 + 0.3, 12.0 + 0.4, t + 2 * DT)   # then 0.5 m diagonally
    assert sm.exit_distance == pytest.approx(1.5)
    assert sm.state == RowState.EXITING
    x, y = 1.3, 12.4
    for k in range(3, 6):                            # 0.25 m steps: on past 2 m, the exit ends
        x += 0.25
        sm.on_odom(x, y, t + k * DT)
        sm.command(t + k * DT)
        if k == 3:
            assert sm.state == RowState.EXITING      # 1.75 m
    assert sm.state == RowState.HALTED and sm.reason.startswith("exit done: 2.")


def test_bad_odometry_samples_are_no_pose_and_no_travel():
    sm, t = _exiting()
    sm.on_odom(0.0, 0.0, t, yaw=0.1)
    assert sm.odom_pose() == (0.0, 0.0, 0.1) and sm.odom_yaw() == 0.1
    for bad in ((math.nan, 0.0), (0.0, math.nan), (math.inf, 0.0), (0.0, -math.inf)):
        sm.on_odom(*bad, t + DT, yaw=0.1)
        assert sm.odom_pose() is None and sm.odom_yaw() is None
    # travel restarts from the next good sample: no crash, no distance across the gap
    sm.on_odom(0.5, 0.0, t + 2 * DT, yaw=0.1)
    sm.on_odom(0.75, 0.0, t + 3 * DT, yaw=0.1)
    assert sm.exit_distance == pytest.approx(0.25)
    # a position without a usable yaw: travel counts, but there is no pose
    sm.on_odom(1.0, 0.0, t + 4 * DT, yaw=math.nan)
    assert sm.odom_pose() is None and sm.exit_distance == pytest.approx(0.5)
    sm.on_odom(1.25, 0.0, t + 5 * DT)                # no yaw at all
    assert sm.odom_pose() is None and sm.exit_distance == pytest.approx(0.75)


def test_odometry_is_fresh_up_to_exactly_odom_timeout():
    sm, t = _exiting(odom_timeout=0.5)
    sm.on_odom(0.0, 0.0, t, yaw=0.0)
    sm.command(t + 0.5)
    assert sm.odom_pose() == (0.0, 0.0, 0.0)
    sm.command(t + 0.5 + DT)
    assert sm.odom_pose() is None
    # a sample exactly odom_timeout after the last one still counts as travel
    sm, t = _exiting(odom_timeout=0.5)
    sm.on_odom(0.0, 0.0, t, yaw=0.0)
    sm.on_odom(0.25, 0.0, t + 0.5, yaw=0.0)
    assert sm.exit_distance == pytest.approx(0.25)
    sm.on_odom(0.5, 0.0, t + 1.0 + DT, yaw=0.0)      # after a gap: not travel
    assert sm.exit_distance == pytest.approx(0.25)


# ---- the target row of the re-acquisition ----------------------------------------------------
def test_the_target_row_test_normalises_by_the_half_width_and_checks_the_angle():
    sm = machine()
    # a vertical image line: 0.34 of the half width off is within 0.35, 0.36 is not
    assert sm.is_target_row(good(bottom_x=256 + 0.34 * 256, top_x=256 + 0.34 * 256), 0.35, 15.0)
    assert not sm.is_target_row(good(bottom_x=256 + 0.36 * 256, top_x=256 + 0.36 * 256),
                                0.35, 15.0)
    # angle to the vertical: 6.25 deg passes a 7 deg bound, not a 6 deg one
    tilted = good(bottom_x=200.0, top_x=256.0)
    assert abs(math.degrees(tilted.heading_error_rad)) == pytest.approx(6.25, abs=0.01)
    assert sm.is_target_row(tilted, 0.35, 7.0) and not sm.is_target_row(tilted, 0.35, 6.0)
    # garbage never is the target row
    assert not sm.is_target_row(None, 0.35, 15.0)
    zero_width = good()
    zero_width.width = 0
    assert not sm.is_target_row(zero_width, 0.35, 15.0)
    nan_row = good()
    nan_row.lateral_offset_px = math.nan
    assert not sm.is_target_row(nan_row, 10.0, 90.0)


# ---- the exit laws with the machine's parameters and limits -----------------------------------
@pytest.mark.parametrize("mode", ["hold", "line", "decay"])
def test_the_exit_twist_is_the_exit_law_with_the_machines_parameters(mode):
    ep = ExitParams(past_end=0.0, mode=mode, heading_gain=0.7, hold_max_omega=0.2, decay=0.3, distance=50.0,
                    duration=30.0)
    limits = RobotLimits(max_v=0.4, max_omega=0.1)
    sm = RowStateMachine(StateMachineParams(exit=ep, limits=limits, exit_confirm_frames=1,
                                            row_timeout=5.0),
                         controller=lambda det: FOLLOW)
    t = 0.0
    for det in [good()] * 20 + [good(shifts=1), eor()]:
        sm.on_odom(0.1 * t, 0.0, t, yaw=0.0)
        sm.on_row(det, t)
        t += DT
    assert sm.state == RowState.EXITING
    law = {"hold": HeadingHoldExit, "line": RowLineExit, "decay": ExitManoeuvre}[mode]
    assert type(sm._exit) is law
    assert sm.exit_start_command.v == pytest.approx(0.4)         # the follow v, clamped
    # the robot turned 0.3 rad off the row during the exit
    for k in range(1, 5):
        now = t + k * DT
        pose = (0.1 * now, 0.0, 0.3)
        sm.on_odom(pose[0], pose[1], now, yaw=pose[2])
        cmd = sm.command(now)
        if mode == "decay":
            ref = ExitManoeuvre(FOLLOW.v, FOLLOW.omega, ep, limits).command(sm.exit_elapsed)
        elif mode == "hold":
            ref = HeadingHoldExit(FOLLOW.v, 0.0, ep, limits).command(sm.exit_elapsed, 0.3)
        else:
            ref = RowLineExit(FOLLOW.v, sm.exit_line, ep, limits).command(sm.exit_elapsed, pose)
        assert tuple(cmd) == pytest.approx(tuple(ref))
        assert cmd.v == pytest.approx(0.4) and abs(cmd.omega) <= 0.1 + 1e-12
    # the same law with the defaults would drive faster and turn harder
    default = {"hold": lambda: HeadingHoldExit(FOLLOW.v, 0.0).command(0.5, 0.3),
               "line": lambda: RowLineExit(FOLLOW.v, sm.exit_line).command(0.5, pose),
               "decay": lambda: ExitManoeuvre(FOLLOW.v, FOLLOW.omega).command(0.5)}[mode]()
    assert default.v == pytest.approx(0.5) and abs(default.omega) > 0.1


def test_the_hold_exit_holds_the_heading_of_the_last_half_second_of_following():
    # yaw 0.2 rad for most of the row, 0.0 over the last 0.5 s: the hold reference is 0.0 (the
    # mean over max(0.5 s, eor_omega_window)), the exit steers to it
    ep = ExitParams(past_end=0.0, mode="hold", distance=50.0)
    sm = RowStateMachine(StateMachineParams(exit=ep, exit_confirm_frames=1, row_timeout=5.0,
                                            eor_omega_window=0.0),
                         controller=lambda det: FOLLOW)
    t = 0.0
    dets = [good()] * 30 + [good(shifts=1), eor()]
    for i, det in enumerate(dets):
        yaw = 0.2 if i < len(dets) - 10 else 0.0
        sm.on_odom(0.0, 0.0, t, yaw=yaw)
        sm.on_row(det, t)
        t += DT
    assert sm.state == RowState.EXITING
    assert sm._exit.yaw_ref == pytest.approx(0.0, abs=1e-9)
    assert "holding heading +0.00 deg" in sm.reason


def test_the_transition_log_is_bounded():
    sm = machine(row_timeout=0.125, recover_frames=1, stop_share=0.0, full_share=0.0)
    t = 0.0
    for _ in range(150):                             # 300 transitions: stop, recover
        sm.on_row(good(), t)
        sm.command(t + 0.25)
        t += 0.5
    assert len(sm.transitions) == 200
    assert sm.transitions[-1].time == pytest.approx(t - 0.5 + 0.25)


def test_reset_at_a_time_logs_the_transition_at_that_time():
    sm = machine()
    for k in range(3):
        sm.on_row(good(), k * DT)
    sm.reset(10.0, reason="next row")
    assert sm.transitions[-1] == (10.0, RowState.FOLLOWING, RowState.WAITING, "next row")
    sm.reset(math.nan)                               # a bad time is ignored, no entry
    assert len(sm.transitions) == 2 and sm.state == RowState.WAITING
    for k in range(3):                               # and the clock goes on from 10 s
        sm.on_row(good(), 10.0 + k * DT)
    assert sm.state == RowState.FOLLOWING
