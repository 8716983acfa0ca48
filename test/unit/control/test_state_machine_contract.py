"""Row-end state machine: the rules that the survivors of the mutation run of 8a6cdad's
state_machine.py (docs/testing.md, fifth pass) showed no test held: numpy flags, what a new or
reset machine reports, the row the controller is given, rows without optional fields, a turn
resumed on fresh rows only, bounds met exactly on a clock of 1/16 s ticks, the odometry samples
behind the hold exit and the turn's row frame, the machine's own exit parameters and limits in
every law it drives, the figures in the reasons it publishes, and bounded memory."""

import math
from collections import deque
from types import SimpleNamespace

import numpy as np
import pytest
from test_exit_line import seen
from test_headland_turn import image_row
from test_state_machine_bend import ODOM, drive_bend
from test_state_machine_field import World
from test_state_machine_rules import DT, FOLLOW, feed, good, machine

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.exit import HeadingHoldExit, RowLineExit, row_end_ahead, wrap
from croprow_ros1.control.headland_turn import row_in_base_link
from croprow_ros1.control.kinematics import arc_step
from croprow_ros1.control.params import CameraMounting, RobotLimits, TurnParams
from croprow_ros1.control.reacquisition import ALIGN_LOOK_S
from croprow_ros1.perception.detection import RowDetection

ZERO = Twist(0.0, 0.0)


def eor(shifts=2, filtered=250.0):
    det = good(shifts=shifts)
    det.eor_detected, det.eor_filtered = True, filtered
    return det


def headland():
    return RowDetection.invalid(shifts=3)


# ---- inputs ---------------------------------------------------------------------------------
def test_numpy_bools_are_flags():
    # a decoded message or a numpy pipeline hands np.bool_, not bool
    sm = machine()
    det = good()
    det.valid = np.bool_(True)
    assert sm.is_good(det)
    det.valid = np.bool_(False)
    assert not sm.is_good(det) and sm.last_problem == "invalid row"
    det = eor()
    det.eor_detected = np.bool_(True)
    assert sm.eor_in_band(det)
    det.eor_detected = np.bool_(False)
    assert not sm.eor_in_band(det)
    # a row without the flag has not detected its end
    assert not sm.eor_in_band(SimpleNamespace(valid=True, shifts=1, eor_filtered=250.0))


def test_the_controller_is_given_the_row():
    sm = RowStateMachine(controller=lambda det: Twist(0.4, 2.0 * det.heading_error_rad))
    rows = [RowDetection.from_points(250.0 - 8.0 * i, 0.0, 260.0, 511.0, confidence=0.9)
            for i in range(4)]
    t = feed(sm, rows[:3])
    sm.on_row(rows[3], t)
    assert sm.command(t) == Twist(0.4, 2.0 * rows[3].heading_error_rad)


def test_rows_without_shifts_are_full_length_rows():
    # a loose row without ``shifts`` reads as a full row (0): the newest full-length row, from
    # which a shifted row's low-confidence allowance (end_approach) is measured
    base = dict(valid=True, anchor_x=250.0, anchor_y=0.0, bottom_x=260.0, bottom_y=511.0,
                heading_error_rad=0.02, lateral_offset_px=4.0, confidence=0.9)
    sm = machine(min_confidence=0.5, end_min_confidence=0.05)
    feed(sm, [SimpleNamespace(**base)] * 3)
    assert sm.state == RowState.FOLLOWING
    assert sm.is_good(SimpleNamespace(**{**base, "confidence": 0.2, "shifts": 1}))


def test_frames_after_a_shifted_row_without_shifts_or_eor_raw_are_no_end_of_row_frames():
    # after good rows with the end in view (shifts 1), a frame counts as the row's end coming
    # down the image only with shifts 3 and a measured end (eor_raw); loose frames missing
    # either count in the share as bad rows, and never crash the machine
    sm = machine()
    t = feed(sm, [good()] * 3 + [good(shifts=1)] * 2)
    end_frame = SimpleNamespace(valid=False, shifts=3, eor_raw=300.0)
    t = feed(sm, [end_frame, SimpleNamespace(valid=False), SimpleNamespace(valid=False, shifts=3)],
             t)
    assert sm.state == RowState.FOLLOWING
    assert sm.good_share == 5 / 7


def test_a_new_or_reset_machine_reports_no_exit_and_no_problem():
    sm = machine(exit=ExitParams(past_end=1.0, distance=2.5))

    def nothing():
        assert sm.state == RowState.WAITING and sm.last_problem == ""
        assert sm.exit_start_command is None and sm.exit_line is None
        assert sm.exit_elapsed == 0.0 and sm.exit_distance == 0.0
        assert sm.exit_target == 2.5          # no row's end measured

    nothing()
    t = feed(sm, [good()] * 3 + [eor()] * 3)
    assert sm.state == RowState.EXITING
    assert sm.exit_start_command == pytest.approx(Twist(0.5, 0.2))
    assert sm.exit_target == pytest.approx(row_end_ahead(eor(), sm.mounting, sm.camera) + 1.0)
    for i in range(4):                      # 0.3 m of odometry, 0.25 s of the exit
        sm.on_odom(0.1 * i, 0.0, t)
        t = feed(sm, [headland()], t)
    assert sm.exit_distance == pytest.approx(0.3) and sm.exit_elapsed > 0.2
    sm.reset(t)
    nothing()


def test_an_end_of_row_before_any_follow_twist_starts_the_exit_at_rest():
    # external follow twists (no controller), none arrived yet when the end of row is confirmed
    # (within follow_timeout): the exit starts from the zero twist, its omega window empty
    sm = machine(controller=False, eor_omega_window=1.0)
    t = feed(sm, [good()] * 3 + [eor()] * 3)
    assert sm.state == RowState.EXITING
    assert sm.exit_start_command == ZERO and sm.command(t) == ZERO


def test_past_end_without_a_row_end_on_the_ground_drives_exit_distance():
    # a camera pitched 10 deg: the end of row near the image top lies above the horizon
    mount = CameraMounting(tilt=math.radians(10.0))
    sm = RowStateMachine(StateMachineParams(exit=ExitParams(past_end=1.0, distance=2.5)),
                         controller=lambda det: FOLLOW, mounting=mount)
    det = eor(filtered=5.0)
    assert row_end_ahead(det, mount, sm.camera) is None
    feed(sm, [good()] * 3 + [det] * 3)
    assert sm.state == RowState.EXITING and sm.exit_target == 2.5
    assert "the row's end" not in sm.reason


# ---- a turn resumes on fresh rows only --------------------------------------------------------
def test_an_interrupted_turn_resumes_after_recover_frames_consecutive_fresh_rows():
    w = World(rows=2)
    w.to_turning()
    while w.sm.state == RowState.TURNING:          # the rows stop: SAFE_STOP
        w.tick(headland(), row=False)
    assert w.sm.state == RowState.SAFE_STOP and w.sm.reason == "no fresh crop_row for 0.3 s"

    def row(lag):
        w.sm.on_odom(w.pose[0], w.pose[1], w.t, yaw=w.pose[2])
        w.sm.on_row(headland(), w.t, stamp=w.t - lag)
        assert w.sm.command(w.t) == ZERO or w.sm.state == RowState.TURNING
        w.t += 0.05
        return w.sm.state

    # stale rows (1 s old) resume nothing, nor does a fresh row between stale ones
    for lag in (1.0, 1.0, 1.0, 0.0, 1.0, 0.0):
        assert row(lag) == RowState.SAFE_STOP, lag
    assert row(0.0) == RowState.TURNING             # the second consecutive fresh row
    assert w.sm.reason == "crop_row and odometry again: turning resumed"


# ---- bounds met exactly (1/16 s ticks) -------------------------------------------------------
def test_recovery_at_a_share_of_exactly_stop_share():
    sm = machine(acquire_frames=2, recover_frames=2, invalid_grace=0.9)
    bad = RowDetection.invalid()
    t = feed(sm, [good()] * 2 + [bad] * 3)
    assert sm.state == RowState.SAFE_STOP and sm.reason == ("good-row share 0.40 < 0.5 over 1 s "
                                                            "(last: invalid row)")
    t = feed(sm, [bad, good()], t)                 # 3 / 7 good, one good row
    assert sm.state == RowState.SAFE_STOP
    feed(sm, [good()], t)                          # 4 / 8 = stop_share, two good rows
    assert sm.state == RowState.FOLLOWING and sm.reason == "good rows again"


def test_end_of_row_frames_hold_for_end_hold_inclusive():
    sm = machine()                                 # end_hold 1 s, invalid_grace 0.3 s
    t = feed(sm, [good()] * 3 + [good(shifts=1)])
    last_good = t - DT
    frame = headland()
    frame.eor_raw = 300.0
    while t <= last_good + 1.0:
        t = feed(sm, [frame], t)
    assert sm.state == RowState.FOLLOWING          # the frame at last_good + end_hold held it
    feed(sm, [frame], t)
    assert sm.state == RowState.SAFE_STOP
    assert sm.reason == "no good crop_row for 0.3 s (last: invalid row)"


def test_no_good_row_reason_when_the_last_row_was_good():
    sm = machine(row_timeout=0.6)                  # invalid_grace 0.3 s
    t = feed(sm, [good()] * 4)
    while sm.state == RowState.FOLLOWING:
        sm.command(t)
        t += DT
    assert sm.reason == "no good crop_row for 0.3 s"


def test_follow_timeout_inclusive():
    sm = machine(controller=False)                 # follow_timeout 0.5 s
    sm.on_follow(*FOLLOW, 0.0)
    t = feed(sm, [good()] * 3)                     # FOLLOWING since 2/16 s
    while t <= 2 * DT + 0.5:
        t = feed(sm, [good()], t)
    assert sm.state == RowState.FOLLOWING
    feed(sm, [good()], t)
    assert sm.state == RowState.SAFE_STOP and sm.reason == "no follow twist for 0.5 s"


def test_exit_distance_by_v_t_only_while_the_odometry_is_older_than_odom_timeout():
    sm = machine(odom_timeout=0.5)
    t = feed(sm, [good()] * 3 + [eor()] * 3)
    assert sm.state == RowState.EXITING
    sm.on_odom(0.0, 0.0, t)
    t0 = t
    t = feed(sm, [headland()], t)                  # the exit's command at t0: v = 0.5
    while t < t0 + 0.5:
        sm.on_row(headland(), t)
        t += DT
    feed(sm, [headland()], t)                      # the odometry exactly 0.5 s old: fresh
    assert sm.exit_distance == 0.0
    feed(sm, [headland()], t + DT)                 # 0.5625 s old: v * t of the last 1/16 s
    assert sm.exit_distance == 0.5 * DT


def test_the_target_row_tolerances_are_inclusive():
    def target(det, tol_offset, tol_deg, **turn):
        sm = RowStateMachine(StateMachineParams(turn=TurnParams(**turn)))
        return sm.is_target_row(det, tol_offset, tol_deg)

    sm = RowStateMachine()
    # the image tests: the bottom point's offset (share of the half width) and angle
    det = RowDetection.from_points(270.0, 0.0, 250.0, 511.0, confidence=0.9)
    off = abs(det.lateral_offset_px) / (det.width / 2.0)
    ang = abs(math.degrees(det.heading_error_rad))
    lateral, heading = row_in_base_link(det, sm.camera, sm.mounting)
    assert abs(math.degrees(heading)) < ang and abs(lateral) < 0.1
    assert target(det, off, 45.0) and not target(det, off * (1 - 1e-9), 45.0)
    assert target(det, 0.5, ang) and not target(det, 0.5, ang * (1 - 1e-9))
    # the ground tests: the row line's lateral offset (share of row_spacing) and heading
    assert target(det, 0.5, 45.0, row_spacing=1.0, acquire_max_lateral=abs(lateral))
    assert not target(det, 0.5, 45.0, row_spacing=1.0,
                      acquire_max_lateral=abs(lateral) * (1 - 1e-9))
    det = RowDetection.from_points(230.0, 0.0, 262.0, 511.0, confidence=0.9)
    ang = abs(math.degrees(det.heading_error_rad))
    ground = abs(math.degrees(row_in_base_link(det, sm.camera, sm.mounting)[1]))
    assert ground > ang
    assert target(det, 0.5, ground) and not target(det, 0.5, ground * (1 - 1e-9))


# ---- the odometry samples behind the hold exit and the turn's row frame ----------------------
def hold_exit_run(before, timeout=60.0, odometry_through=True):
    """Follow a straight row along x (yaw 0) on 1/16 s ticks, odometry only ``before`` ticks
    before the end of row (tick 30, FOLLOWING from tick 2) and (``odometry_through``) every
    tick from then on, through the hold exit (2 m) to its end. Returns (machine, reason of the
    exit's start, pose, time)."""
    sm = RowStateMachine(
        StateMachineParams(exit_confirm_frames=1,
                           exit=ExitParams(mode="hold", past_end=0.0, distance=2.0),
                           turn=TurnParams(rows=2, headland_depth=4.0, timeout=timeout)),
        controller=lambda det: Twist(0.5, 0.0))
    exit_tick = 30
    pose, t = (0.0, 0.0, 0.0), 0.0
    for i in range(exit_tick + 1):
        if exit_tick - i in before:
            sm.on_odom(pose[0], pose[1], t, yaw=pose[2])
        sm.on_row(good() if i < exit_tick else eor(), t)
        cmd = sm.command(t)
        pose, t = arc_step(pose, cmd.v, cmd.omega, DT), t + DT
    assert sm.state == RowState.EXITING
    started = sm.reason
    while sm.state == RowState.EXITING and t < 30.0:
        pose, t = tick_on_odometry(sm, pose, t, odometry_through)
    return sm, started, pose, t


def tick_on_odometry(sm, pose, t, odometry=True):
    if odometry:
        sm.on_odom(pose[0], pose[1], t, yaw=pose[2])
    sm.on_row(headland(), t)
    cmd = sm.command(t)
    return arc_step(pose, cmd.v, cmd.omega, DT), t + DT


@pytest.mark.parametrize("before, exit_kind, end", [
    # three yaw samples within the last max(0.5, eor_omega_window) = 1 s, the oldest exactly
    # 1 s before the exit: the hold exit, and the turn planned on the row heading they give
    ((16, 8, 0), "holding heading", RowState.TURNING),
    # only two within it (the third 1.25 s before): no hold, no row heading, no headland turn
    ((20, 8, 0), "omega_EOR=", RowState.HALTED),
])
def test_the_hold_and_the_turns_row_frame_need_three_yaw_samples_within_the_window(
        before, exit_kind, end):
    sm, started, _, _ = hold_exit_run(before)
    assert exit_kind in started, started
    assert sm.state == end, sm.reason
    if end == RowState.HALTED:
        assert sm.reason.endswith("; no headland turn: no fresh odometry through the exit")


def test_odometry_lost_during_the_exit_halts_it_without_a_turn():
    # the exit started with the row heading and the start pose on odometry; without odometry
    # the hold commands zero, the exit ends after its duration (20 s), and no turn is driven
    sm, started, _, _ = hold_exit_run((16, 8, 0), odometry_through=False)
    assert "holding heading" in started
    assert sm.state == RowState.HALTED
    assert sm.reason == "exit done: 20 s; no headland turn: no fresh odometry through the exit"


def test_the_turn_timeout_inclusive():
    sm, _, pose, t = hold_exit_run((16, 8, 0), timeout=1.0)
    assert sm.state == RowState.TURNING
    started = t - DT                               # the tick that ended the exit
    while t <= started + 1.0:
        pose, t = tick_on_odometry(sm, pose, t)
    assert sm.state == RowState.TURNING            # exactly 1 s of turning at the last tick
    tick_on_odometry(sm, pose, t)
    assert sm.state == RowState.HALTED
    assert sm.reason == "headland turn and re-acquisition not done after 1 s"


# ---- the machine's own exit parameters and limits in every law it drives ---------------------
def straight_to_exit(p, row_y=0.0):
    """Follow the row Y = row_y along x on odometry (yaw 0); the end of row at x = 4.5.
    Returns (machine, odometry pose at the exit's start, its time)."""
    sm = RowStateMachine(p, controller=lambda det: Twist(0.5, 0.0))
    pose, t = (0.0, 0.0, 0.0), 0.0
    while sm.state != RowState.EXITING and t < 20.0:
        sm.on_odom(pose[0], pose[1], t, yaw=pose[2])
        det = seen(pose, row_y, shifts=0 if pose[0] < 4.5 else 2)
        if pose[0] >= 4.5:
            det.eor_detected, det.eor_filtered = True, 250.0
        sm.on_row(det, t)
        if sm.state == RowState.EXITING:
            return sm, sm.odom_pose(), t
        cmd = sm.command(t)
        pose, t = arc_step(pose, cmd.v, cmd.omega, DT), t + DT
    raise AssertionError(sm.reason)


@pytest.mark.parametrize("mode", ["line", "hold"])
def test_the_exit_laws_use_the_machines_exit_parameters_and_limits(mode):
    ep = ExitParams(mode=mode, heading_gain=1.0, hold_max_omega=0.6)
    lim = RobotLimits(max_omega=0.4)
    sm, (x, y, _), t = straight_to_exit(
        StateMachineParams(exit_confirm_frames=1, exit=ep, limits=lim))
    v = sm.exit_start_command.v
    for yaw in (0.1, -0.5):                         # the robot turned off the row
        sm.on_odom(x, y, t, yaw=yaw)
        cmd = sm.command(t)
        if mode == "line":
            law = RowLineExit(v, sm.exit_line, ep, lim).command(sm.exit_elapsed, (x, y, yaw))
            default = RowLineExit(v, sm.exit_line).command(sm.exit_elapsed, (x, y, yaw))
        else:
            law = HeadingHoldExit(v, 0.0, ep, lim).command(sm.exit_elapsed, yaw)
            default = HeadingHoldExit(v, 0.0).command(sm.exit_elapsed, yaw)
        assert cmd == law and cmd != default, yaw
        assert abs(cmd.omega) <= 0.4


def test_the_line_exits_reason_gives_the_robots_offset_from_the_row_line():
    p = StateMachineParams(exit_confirm_frames=1,
                           exit=ExitParams(past_end=0.0, line_heading_weight=1.0))
    sm, (x, y, yaw), _ = straight_to_exit(p, row_y=0.1)
    _, e, herr = sm.exit_line.offset(x, y, yaw)
    assert abs(e) == pytest.approx(0.1, abs=0.005) and sm.exit_line.curvature == 0.0
    assert sm.reason == (f"end of row (tracking the row line on odometry: robot {100 * e:+.1f} "
                         f"cm, {math.degrees(herr):+.2f} deg off it, 1 frames)")


def test_a_bent_line_exits_reason_gives_the_bend():
    sm, _ = drive_bend(15.0, rows=1, until=RowState.EXITING)
    line = sm.exit_line
    assert line.curvature == pytest.approx(1 / 15.0, rel=0.2)
    assert (f", bend radius {1 / line.curvature:+.0f} m for {line.length:.2f} m, 1 frames)"
            in sm.reason)


@pytest.mark.parametrize("window", [0.5, 2.0])
def test_the_holds_lag_on_a_bend_is_taken_over_the_omega_window(window):
    # the hold, the mean yaw over the last eor_omega_window, lags the row's direction on a bend
    # by curvature x v x window / 2 (test_state_machine_bend at the default 1 s): with that
    # added, the blended heading is the row's at the robot for any window
    R = 8.0
    sm, path = drive_bend(R, rows=1, until=RowState.EXITING, eor_omega_window=window)
    x, y, _ = path[-1]
    true_heading = math.atan2(y - R, x) + math.pi / 2 + ODOM[2]
    assert math.degrees(abs(wrap(sm.exit_line.heading - true_heading))) < 0.15


def test_a_bend_of_a_radius_between_half_and_all_of_line_max_radius_is_a_bend():
    sm, _ = drive_bend(70.0, rows=1, until=RowState.EXITING)   # line_max_radius 100 m
    assert sm.exit_line.curvature == pytest.approx(1 / 70.0, rel=0.3)


def test_the_turn_and_the_approach_keep_the_machines_limits():
    w = World(rows=2)
    w.sm = RowStateMachine(
        StateMachineParams(exit=ExitParams(distance=2.0), limits=RobotLimits(max_omega=0.5),
                           turn=TurnParams(rows=2, headland_depth=4.0, entry_max_lateral=0.2)),
        controller=lambda det: Twist(0.5, 0.0))
    w.to_turning()

    def turned_off(by):
        # the odometry says the robot turned ``by`` off its path: the law asks for more than
        # the limit, the command keeps it
        x, y, yaw = w.pose
        w.sm.on_odom(x, y, w.t, yaw=yaw + by)
        cmd = w.sm.command(w.t)
        assert 0.5 - 1e-9 <= abs(cmd.omega) <= 0.5, cmd

    turned_off(1.0)
    w.until(RowState.ACQUIRING, headland)
    for _ in range(int(ALIGN_LOOK_S / DT) + 1):   # no row seen standing: the approach
        w.tick(headland())
    turned_off(-1.0)
    # the approach's reason: the row 10 cm left of base_link in each of the last 3 rows
    det = seen((0.0, 0.0, 0.0), 0.1)
    lateral, heading = row_in_base_link(det, w.sm.camera, w.sm.mounting)
    w.until(RowState.FOLLOWING, lambda: seen((0.0, 0.0, 0.0), 0.1))
    assert w.sm.reason.endswith(f" (lateral {100 * lateral:+.1f} cm, heading "
                                f"{math.degrees(heading):+.2f} deg at base_link over 3 rows)")
    assert abs(100 * lateral - 10.0) < 0.01


def test_the_entry_tolerances_are_inclusive():
    # the row line on the ground exactly entry_max_lateral and entry_max_heading_deg off
    # base_link in each of the last acquire_frames rows: aligned, the next row is followed
    mount, cam = CameraMounting(), RowStateMachine().camera
    det = image_row(0.02, math.radians(1.5), mount, cam)
    lateral, heading = row_in_base_link(det, cam, mount)
    assert lateral == pytest.approx(0.02) and heading == pytest.approx(math.radians(1.5))

    def entered(scale):
        w = World(rows=2)
        w.sm = RowStateMachine(
            StateMachineParams(exit=ExitParams(distance=2.0), turn=TurnParams(
                rows=2, headland_depth=4.0, entry_max_lateral=abs(lateral) * scale,
                entry_max_heading_deg=abs(math.degrees(heading)) * scale)),
            controller=lambda d: Twist(0.5, 0.0), mounting=mount, camera=cam)
        w.to_turning()
        w.until(RowState.ACQUIRING, headland)
        for _ in range(5):
            w.tick(det)
        return w.sm.state == RowState.FOLLOWING

    assert entered(1.0) and not entered(1 - 1e-9)


def test_the_approach_steers_by_vision_only_after_acquire_frames_consistent_rows():
    omega = {"follow": 0.0}
    w = World(rows=2)
    w.sm = RowStateMachine(
        StateMachineParams(exit=ExitParams(distance=2.0),
                           turn=TurnParams(rows=2, headland_depth=4.0, entry_max_lateral=0.001)),
        controller=lambda det: Twist(0.5, omega["follow"]))
    w.to_turning()
    w.until(RowState.ACQUIRING, headland)
    sm = w.sm
    omega["follow"] = 0.3
    row = seen((0.0, 0.0, 0.0), 0.05)              # consistent, not aligned (5 cm > 1 mm)
    blind = sm.command(w.t)
    for n in (1, 2):
        sm.on_row(row, w.t)
        assert sm.command(w.t) == blind, n         # the approach on odometry
    sm.on_row(row, w.t)
    speed = min(sm.params.turn.acquire_speed, sm.params.limits.max_v)
    assert sm.command(w.t) == pytest.approx(Twist(speed, 0.3 * speed / 0.5))  # follow, slower


class ExternalFollow(World):
    """test_state_machine_field's world with the node's wiring: no controller, the follow
    twist arrives on its own (cmd_vel_follow), each tick before the row."""

    follow = Twist(0.5, 0.0)

    def tick(self, det, odom=True, row=True):
        self.sm.on_follow(*self.follow, self.t)
        return super().tick(det, odom, row)


def test_the_approach_steers_by_a_follow_twist_no_older_than_the_newest_good_row():
    w = ExternalFollow(rows=2)
    w.sm = RowStateMachine(StateMachineParams(
        exit=ExitParams(distance=2.0),
        turn=TurnParams(rows=2, headland_depth=4.0, entry_max_lateral=0.001)))
    w.to_turning()
    w.until(RowState.ACQUIRING, headland)
    sm, t = w.sm, w.t
    speed = min(sm.params.turn.acquire_speed, sm.params.limits.max_v)
    follow_path = Twist(speed, 0.3 * speed / 0.5)
    row = seen((0.0, 0.0, 0.0), 0.05)              # consistent, not aligned
    sm.on_follow(0.5, 0.3, t)
    for i in range(3):                             # locked on the third row
        sm.on_row(row, t + 0.05 * i)
    # the follow twist (t) is older than the newest good row (t + 0.1 s): the approach line
    assert sm.command(t + 0.1) != pytest.approx(follow_path)
    sm.on_follow(0.5, 0.3, t + 0.1)
    assert sm.command(t + 0.1) == pytest.approx(follow_path)


# ---- memory -----------------------------------------------------------------------------------
def test_a_long_row_keeps_bounded_memory():
    # 30 Hz rows with odometry: after 100 s (3000 rows) the machine's histories stop growing
    sm = RowStateMachine(StateMachineParams(invalid_grace=1.0),
                         controller=lambda det: Twist(0.5, 0.0))
    det = seen((0.0, 0.0, 0.0))

    def run(n, t):
        for _ in range(n):
            sm.on_odom(0.5 * t, 0.0, t, yaw=0.0)
            sm.on_row(det, t)
            t += 1.0 / 30.0
        return t

    def held():
        return sum(len(v) for v in vars(sm).values() if isinstance(v, deque))

    t = run(3050, 0.0)
    assert sm.state == RowState.FOLLOWING
    first = held()
    run(50, t)
    assert held() == first
