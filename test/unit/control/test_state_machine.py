"""Row-end state machine, exit manoeuvre and watchdog on a simulated clock."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from croprow_ros1.control import (
    ExitManoeuvre,
    ExitParams,
    RowState,
    RowStateMachine,
    StateMachineParams,
    Twist,
)
from croprow_ros1.perception.detection import RowDetection

DT = 0.05  # 20 Hz
FOLLOW = Twist(0.5, 0.2)


def good(**kw):
    return RowDetection.from_points(250.0, 0.0, 260.0, 511.0, confidence=0.9, **kw)


def eor(value=250.0):
    det = RowDetection.invalid(shifts=2)
    det.eor_detected, det.eor_filtered = True, value
    return det


def machine(**kw):
    return RowStateMachine(StateMachineParams(**kw), controller=lambda det: FOLLOW)


def run(sm, dets, t0=0.0):
    """Feed one detection per tick; return (time after, commands)."""
    t, out = t0, []
    for det in dets:
        sm.update(det, t)
        out.append(sm.command(t))
        t += DT
    return t, out


def follow(sm):
    t, _ = run(sm, [good()] * 3)
    assert sm.state == RowState.FOLLOWING
    return t


def test_waiting_until_the_row_is_acquired():
    sm = machine(acquire_frames=3)
    assert sm.state == RowState.WAITING and tuple(sm.command(0.0)) == (0.0, 0.0)
    t, out = run(sm, [good(), good()])
    assert sm.state == RowState.WAITING and all(tuple(c) == (0, 0) for c in out)
    run(sm, [good()], t)
    assert sm.state == RowState.FOLLOWING and sm.command(t) == FOLLOW


def test_invalid_or_unconfident_rows_do_not_acquire():
    sm = machine(min_confidence=0.5)
    low = good()
    low.confidence = 0.1
    run(sm, [RowDetection.invalid(), low, good(), low, good(), good()])
    assert sm.state == RowState.WAITING


def test_exit_starts_in_the_band_decays_and_halts():
    sm = machine(exit=ExitParams(decay=0.5, duration=2.0), eor_omega_window=0.0)
    t = follow(sm)
    above = eor(150.0)                  # EOR above the band: the EOR filter does not flag it
    above.eor_detected = False
    run(sm, [above], t)                 # keep following
    assert sm.state == RowState.FOLLOWING
    t += DT
    sm.on_row(eor(250.0), t)
    assert sm.state == RowState.EXITING
    assert sm.exit_start_command == FOLLOW
    t0 = t
    for k in range(1, 40):                # rows keep coming (invalid: the row has ended)
        now = t0 + k * DT
        sm.on_row(RowDetection.invalid(shifts=2), now)
        cmd = sm.command(now)
        if now - t0 < 2.0 - 1e-9:
            assert sm.state == RowState.EXITING
            assert cmd.v == FOLLOW.v
            assert cmd.omega == pytest.approx(FOLLOW.omega * math.exp(-0.5 * (now - t0)))
        else:
            assert sm.state == RowState.HALTED and tuple(cmd) == (0.0, 0.0)
    # HALTED ignores rows until reset; reset returns to WAITING for the next row
    run(sm, [good()] * 5, t0 + 3.0)
    assert sm.state == RowState.HALTED
    sm.reset()
    assert sm.state == RowState.WAITING
    run(sm, [good()] * 3, t0 + 4.0)
    assert sm.state == RowState.FOLLOWING


def test_unflagged_or_nan_eor_does_not_exit():
    sm = machine()
    t = follow(sm)
    unflagged = eor(250.0)
    unflagged.eor_detected = False
    run(sm, [unflagged, good(), eor(math.nan), good()], t)
    assert sm.state == RowState.FOLLOWING


def test_exit_omega_window_averages_the_follow_commands():
    omegas = iter([0.1, 0.3, 0.2, 0.6])
    sm = RowStateMachine(StateMachineParams(acquire_frames=1, eor_omega_window=0.12),
                         controller=lambda det: Twist(0.5, next(omegas)))
    run(sm, [good()] * 4)  # follow omegas at t = 0, .05, .1, .15
    sm.on_row(eor(), 0.2)
    assert sm.exit_start_command.omega == pytest.approx((0.2 + 0.6) / 2)  # t >= 0.08


def test_watchdog_stale_rows_stop_and_recover():
    sm = machine(row_timeout=0.3, recover_frames=2)
    t = follow(sm)
    assert sm.command(t + 0.29 - DT) == FOLLOW
    assert tuple(sm.command(t + 0.31)) == (0.0, 0.0)
    assert sm.state == RowState.SAFE_STOP and "crop_row" in sm.reason
    t += 0.4
    run(sm, [good()], t)
    assert sm.state == RowState.SAFE_STOP   # one good row is not enough
    run(sm, [good()], t + DT)
    assert sm.state == RowState.FOLLOWING and sm.command(t + DT) == FOLLOW


def test_watchdog_invalid_rows_after_grace():
    sm = machine(invalid_grace=0.5)
    t = follow(sm)
    t, out = run(sm, [RowDetection.invalid()] * 10, t)   # 0.45 s of invalid rows: hold
    assert sm.state == RowState.FOLLOWING and out[-1] == FOLLOW
    run(sm, [RowDetection.invalid()] * 3, t)
    assert sm.state == RowState.SAFE_STOP and tuple(sm.command(t + 0.1)) == (0.0, 0.0)


def test_external_follow_twist_timeout():
    sm = RowStateMachine(StateMachineParams(follow_timeout=0.3, invalid_grace=1.0))
    t = 0.0
    for _ in range(3):
        sm.on_row(good(), t)
        t += DT
    assert sm.state == RowState.FOLLOWING
    assert tuple(sm.command(t)) == (0.0, 0.0)     # no follow twist yet
    sm.on_follow(0.4, -0.1, t)
    assert sm.command(t) == Twist(0.4, -0.1)
    for _ in range(8):                            # rows keep coming, follow twists stop
        t += DT
        sm.on_row(good(), t)
    assert sm.state == RowState.SAFE_STOP and "follow" in sm.reason


def test_stale_input_while_exiting_pauses_the_exit_clock():
    sm = machine(exit=ExitParams(duration=1.0))
    t = follow(sm)
    sm.on_row(eor(), t)
    t0 = t
    run(sm, [RowDetection.invalid()] * 10, t + DT)      # 0.5 s of exit
    assert sm.state == RowState.EXITING
    t = t0 + 10 * DT
    assert tuple(sm.command(t + 0.5)) == (0.0, 0.0)
    assert sm.state == RowState.SAFE_STOP
    assert sm.exit_elapsed == pytest.approx(0.5 + 0.3, abs=DT)
    elapsed = sm.exit_elapsed
    sm.on_row(RowDetection.invalid(), t + 5.0)          # input back: exit resumes
    assert sm.state == RowState.EXITING
    assert sm.exit_elapsed == pytest.approx(elapsed)
    sm.command(t + 5.0 + (1.0 - elapsed) + 0.01)
    assert sm.state == RowState.HALTED


def test_clock_jumping_back_resets():
    sm = machine()
    t = follow(sm)
    sm.command(t - 10.0)
    assert sm.state == RowState.WAITING


def test_non_finite_time_is_ignored_and_gives_zero():
    sm = machine()
    t = follow(sm)
    assert tuple(sm.command(math.nan)) == (0.0, 0.0)
    assert sm.state == RowState.FOLLOWING and sm.command(t) == FOLLOW


def test_controller_garbage_never_reaches_the_output():
    outputs = iter([Twist(math.nan, 0.1), Twist(5.0, -1e300), "junk"])

    def bad_controller(det):
        return next(outputs)

    sm = RowStateMachine(StateMachineParams(acquire_frames=1), controller=bad_controller)
    sm.on_row(good(), 0.0)
    assert tuple(sm.command(0.0)) == (0.0, 0.0)
    sm.on_row(good(), 0.05)
    assert tuple(sm.command(0.05)) == (1.0, -2.0)
    sm.on_row(good(), 0.1)
    assert tuple(sm.command(0.1)) == (0.0, 0.0)


def test_exit_manoeuvre_decay_and_halt():
    ex = ExitManoeuvre(0.5, 0.4, ExitParams(decay=0.01, duration=20.0))
    for t in (0.0, 1.0, 10.0, 19.9):
        assert ex.command(t) == pytest.approx((0.5, 0.4 * math.exp(-0.01 * t)))
    assert tuple(ex.command(20.0)) == (0.0, 0.0) and ex.done(20.0) and ex.done(math.nan)
    assert tuple(ExitManoeuvre(math.nan, 0.3).command(0.0)) == (0.0, 0.0)
    assert ExitManoeuvre(0.5, 9.0).command(0.0).omega == 2.0


floats = st.floats(allow_nan=True, allow_infinity=True)
detections = st.one_of(
    st.none(),
    st.builds(RowDetection, valid=st.booleans(), anchor_x=floats, anchor_y=floats,
              bottom_x=floats, bottom_y=floats, theta_rad=floats, offset_px=floats,
              shifts=st.integers(0, 2), eor_detected=st.booleans(), eor_filtered=floats,
              confidence=floats))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(detections, st.floats(0.0, 0.5), floats, floats), max_size=60))
def test_any_input_sequence_gives_finite_bounded_twists(steps):
    sm = RowStateMachine(StateMachineParams(acquire_frames=1, exit=ExitParams(duration=0.5)))
    t = 0.0
    for det, dt, v, omega in steps:
        t += dt
        sm.on_follow(v, omega, t)
        sm.update(det, t)
        cmd = sm.command(t)
        assert math.isfinite(cmd.v) and math.isfinite(cmd.omega)
        assert abs(cmd.v) <= 1.0 and abs(cmd.omega) <= 2.0
        if sm.state in (RowState.WAITING, RowState.HALTED, RowState.SAFE_STOP):
            assert tuple(cmd) == (0.0, 0.0)
