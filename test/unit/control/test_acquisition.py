"""Acquisition by cameras that see the row's end from the start, and the acquisition turn-in."""

import math

import pytest

from croprow_ros1.control import RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.headland_turn import row_in_base_link
from croprow_ros1.perception.detection import RowDetection

DT = 1.0 / 15.0
FOLLOW = Twist(0.5, 0.2)
ZERO = Twist(0.0, 0.0)


def machine(**kw):
    return RowStateMachine(StateMachineParams(**kw), controller=lambda det: FOLLOW)


def row(top=200.0, bottom=300.0, confidence=0.9, shifts=0):
    return RowDetection.from_points(top, 0.0, bottom, 511.0, confidence=confidence,
                                    shifts=shifts)


def tick(sm, det, t, yaw=0.0, odom=True):
    if odom:
        sm.on_odom(0.0, 0.0, t, yaw=yaw)
    sm.update(det, t)
    return sm.command(t)


# ---- shifted rows continuing a confident row --------------------------------------------------
def test_a_camera_that_sees_the_rows_end_from_the_start_acquires_and_holds_its_row():
    """No full-length row ever (the end in view from the start): a confident shifted row, then
    the scan's own lower-scored rows of the same row (heldout_camera_high seed 103: 0.17-0.22,
    the row within 6 px of the truth) acquire and hold it."""
    sm = machine(min_confidence=0.3, end_min_confidence=0.02, end_approach=1.0)
    t = 0.0
    for det in [row(shifts=1)] + [row(top=204.0, bottom=298.0, confidence=0.05, shifts=1)] * 2:
        tick(sm, det, t, odom=False)
        t += DT
    assert sm.state == RowState.FOLLOWING and sm.last_problem == ""
    for _ in range(10):                             # 0.67 s < end_approach: still good
        tick(sm, row(top=204.0, bottom=298.0, confidence=0.05, shifts=1), t, odom=False)
        t += DT
    assert sm.state == RowState.FOLLOWING and sm.last_problem == ""
    # a weak shifted row elsewhere (both ends 60 px off) does not continue it
    assert not sm.is_good(row(top=264.0, bottom=358.0, confidence=0.05, shifts=1))
    assert not sm.is_good(row(top=204.0, bottom=298.0, confidence=0.05, shifts=0))  # full: 0.3


def test_weak_shifted_rows_count_only_within_end_approach_of_the_last_confident_row():
    sm = machine(min_confidence=0.3, end_min_confidence=0.02, end_approach=1.0, end_gate_px=40.0)
    weak = row(confidence=0.05, shifts=2)
    tick(sm, weak, 0.0, odom=False)
    assert "confidence" in sm.last_problem            # alone: never
    tick(sm, row(shifts=2), DT, odom=False)           # a confident shifted row at DT
    sm.on_row(weak, DT + 1.0)
    assert sm.last_problem == ""
    sm.on_row(weak, DT + 1.0 + DT)
    assert sm.last_problem == "confidence 0.050 < 0.3"


def test_the_continuation_gate_is_inclusive():
    sm = machine(min_confidence=0.3, end_min_confidence=0.02, end_gate_px=40.0)
    tick(sm, row(shifts=1), 0.0, odom=False)
    assert sm.is_good(row(top=240.0, bottom=340.0, confidence=0.05, shifts=1))
    sm = machine(min_confidence=0.3, end_min_confidence=0.02, end_gate_px=40.0)
    tick(sm, row(shifts=1), 0.0, odom=False)
    assert not sm.is_good(row(top=240.5, bottom=340.5, confidence=0.05, shifts=1))


# ---- the acquisition turn-in ------------------------------------------------------------------
def heading_of(sm, det):
    return row_in_base_link(det, sm.camera, sm.mounting)[1]


def test_a_row_seen_but_not_confirmed_turns_the_robot_on_the_spot_towards_it():
    sm = machine()
    det = row()                                      # slanted: the row leans off the robot
    psi = heading_of(sm, det)
    assert abs(math.degrees(psi)) > 3.0
    assert tick(sm, det, 0.0) == ZERO                # a good row: the streak counts, no turn
    out = tick(sm, RowDetection.invalid(shifts=3), DT)  # not confirmed: the turn-in
    assert out.v == 0.0 and out.omega * psi > 0.0
    assert abs(out.omega) <= sm.params.acquire_turn_omega + 1e-12
    assert sm.state == RowState.WAITING
    # on odometry to the row's direction, then it stands still
    assert tick(sm, RowDetection.invalid(shifts=3), 2 * DT, yaw=psi / 2).omega * psi > 0.0
    assert tick(sm, RowDetection.invalid(shifts=3), 3 * DT, yaw=psi) == ZERO


def test_the_turn_in_is_bounded_by_acquire_turn_deg_from_the_first_good_row():
    sm = machine(acquire_turn_deg=2.0)
    det = row()
    psi = heading_of(sm, det)
    tick(sm, det, 0.0, yaw=0.3)
    lim = 0.3 + math.copysign(math.radians(2.0), psi)
    assert tick(sm, RowDetection.invalid(shifts=3), DT, yaw=0.3).omega * psi > 0.0
    # a row seen again from a turned yaw aims no farther than the bound from the first yaw
    tick(sm, det, 2 * DT, yaw=lim)
    assert tick(sm, RowDetection.invalid(shifts=3), 3 * DT, yaw=lim) == ZERO


@pytest.mark.parametrize("case", ["no odometry", "disabled", "row too old", "no row"])
def test_the_turn_in_needs_fresh_odometry_a_recent_good_row_and_a_bound(case):
    sm = machine(acquire_turn_deg=0.0 if case == "disabled" else 30.0, good_window=1.0,
                 row_timeout=5.0)
    odom = case != "no odometry"
    if case != "no row":
        tick(sm, row(), 0.0, odom=odom)
    t = DT if case != "row too old" else 1.2
    out = tick(sm, RowDetection.invalid(shifts=3), t, odom=odom)
    assert out == ZERO and sm.state == RowState.WAITING


def test_confirmed_rows_acquire_without_a_turn_in_and_stale_rows_stop_it():
    sm = machine()
    outs = [tick(sm, row(), k * DT) for k in range(3)]
    assert sm.state == RowState.FOLLOWING and outs[:2] == [ZERO, ZERO] and outs[2] == FOLLOW
    sm = machine()
    tick(sm, row(), 0.0)
    assert tick(sm, RowDetection.invalid(shifts=3), DT).omega != 0.0
    sm.on_odom(0.0, 0.0, 0.5, yaw=0.0)                # no fresh CropRow for row_timeout
    assert sm.command(0.5) == ZERO and sm.state == RowState.SAFE_STOP


def test_a_chain_of_weak_rows_cannot_drift_away_from_the_confident_row():
    # each weak row within the gate of the one before, but drifting: a neighbour a few frames on
    sm = machine(min_confidence=0.3, end_min_confidence=0.02, end_gate_px=40.0)
    tick(sm, row(shifts=1), 0.0, odom=False)
    goods = []
    for k in range(1, 5):
        det = row(top=200.0 + 25.0 * k, bottom=300.0 + 25.0 * k, confidence=0.05, shifts=1)
        goods.append(sm.is_good(det))
        sm.on_row(det, k * DT)
    assert goods == [True, False, False, False]


def test_the_gate_holds_at_the_image_middle_too():
    # the bottom within the gate, the middle 60 px off: another line through the same bottom
    sm = machine(min_confidence=0.3, end_min_confidence=0.02, end_gate_px=40.0)
    tick(sm, row(shifts=1), 0.0, odom=False)
    assert not sm.is_good(row(top=320.0, bottom=300.0, confidence=0.05, shifts=1))
    assert sm.is_good(row(top=230.0, bottom=300.0, confidence=0.05, shifts=1))


def test_an_odometry_yaw_jump_does_not_unbound_the_turn_in():
    # the odom frame reset (yaw 2.5 -> 0 rad in one sample): the bound follows the jump
    sm = machine(acquire_turn_deg=10.0)
    det = row()
    psi = heading_of(sm, det)
    tick(sm, det, 0.0, yaw=2.5)
    yaw, t, turned = 0.0, DT, 0.0
    for k in range(300):                             # good and lost rows alternating
        out = tick(sm, det if k % 2 else RowDetection.invalid(shifts=3), t, yaw=yaw)
        yaw += out.omega * DT
        turned += out.omega * DT
        t += DT
        if sm.state != RowState.WAITING:
            break
    assert sm.state == RowState.WAITING
    assert abs(turned) <= math.radians(10.0) + sm.params.acquire_turn_omega * DT
    assert turned * psi > 0.0


def test_back_from_safe_stop_the_old_row_turns_nothing():
    sm = machine()
    tick(sm, row(), 0.0)
    assert tick(sm, RowDetection.invalid(shifts=3), DT).omega != 0.0
    sm.on_odom(0.0, 0.0, 0.5, yaw=0.0)                # no fresh CropRow: SAFE_STOP
    assert sm.command(0.5) == ZERO and sm.state == RowState.SAFE_STOP
    out = tick(sm, RowDetection.invalid(shifts=3), 0.6)   # a fresh bad row: WAITING again
    assert sm.state == RowState.WAITING and out == ZERO   # within good_window of the old row
