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
from croprow_ros1.control.params import TurnParams
from croprow_ros1.perception.detection import RowDetection

DT = 0.05  # 20 Hz
FOLLOW = Twist(0.5, 0.2)


def good(**kw):
    return RowDetection.from_points(250.0, 0.0, 260.0, 511.0, confidence=0.9, **kw)


def eor(value=250.0, valid=True):
    """A row near its end: shifts 2, the filtered end of row at ``value``."""
    det = (RowDetection.from_points(250.0, 204.8, 260.0, 511.0, confidence=0.9, shifts=2)
           if valid else RowDetection.invalid(shifts=2))
    det.eor_detected, det.eor_filtered = True, value
    return det


def headland():
    """What the camera reports past the row's end: no row."""
    return RowDetection.invalid(shifts=2)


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
    t, _ = run(sm, [eor(250.0)] * 2, t)
    assert sm.state == RowState.FOLLOWING   # not confirmed yet (exit_confirm_frames = 3)
    sm.on_row(eor(250.0), t)
    assert sm.state == RowState.EXITING
    assert sm.exit_start_command == FOLLOW
    t0 = t
    for k in range(1, 40):                # rows keep coming (invalid: the row has ended)
        now = t0 + k * DT
        sm.on_row(headland(), now)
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
    run(sm, [good(shifts=1)] * 4)  # follow omegas at t = 0, .05, .1, .15 (the end in view)
    sm.on_row(eor(valid=False), 0.2)
    sm.on_row(eor(valid=False), 0.2)
    sm.on_row(eor(valid=False), 0.2)
    assert sm.state == RowState.EXITING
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
    sm = machine(invalid_grace=0.5, stop_share=0.0, full_share=0.0)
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
    sm = machine(exit=ExitParams(duration=1.0), exit_confirm_frames=1)
    t = follow(sm)
    sm.on_row(eor(), t)
    t0 = t
    run(sm, [headland()] * 10, t + DT)      # 0.5 s of exit
    assert sm.state == RowState.EXITING
    t = t0 + 10 * DT
    assert tuple(sm.command(t + 0.5)) == (0.0, 0.0)
    assert sm.state == RowState.SAFE_STOP
    assert sm.exit_elapsed == pytest.approx(0.5 + 0.3, abs=DT)
    elapsed = sm.exit_elapsed
    # an invalid CropRow never resumes the exit (it would drive blind): stays stopped
    t, out = run(sm, [headland()] * 20, t + 5.0)
    assert sm.state == RowState.SAFE_STOP and all(tuple(c) == (0, 0) for c in out)
    assert sm.exit_elapsed == pytest.approx(elapsed)
    # good rows again: the rows are there after all, follow them (the EOR may exit again)
    t, _ = run(sm, [good()] * 2, t)
    assert sm.state == RowState.SAFE_STOP   # the share (1 s window) is still below 0.5
    run(sm, [good()] * 9, t)
    assert sm.state == RowState.FOLLOWING and "good rows" in sm.reason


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


# -- issue #8: stale, intermittent and false rows ---------------------------------------------

def test_stale_rows_are_not_good_rows():
    """Freshness is judged by the image stamp, not by the arrival time."""
    sm = machine(max_age=0.25)
    t = 0.0
    for _ in range(10):                     # 0.4 s old on arrival: never acquired
        sm.on_row(good(), t, stamp=t - 0.4)
        assert tuple(sm.command(t)) == (0.0, 0.0)
        t += DT
    assert sm.state == RowState.WAITING and "stale" in sm.last_problem
    for _ in range(12):                     # 0.2 s old: fresh enough (and the share recovers)
        sm.on_row(good(), t, stamp=t - 0.2)
        t += DT
    assert sm.state == RowState.FOLLOWING
    assert sm.command(t - DT).v > 0.0      # moving (slower: stale rows are still in the window)
    # the rows turn stale (a slow pipeline): zero within invalid_grace of the last good stamp
    last_good = t - DT - 0.2
    stop = None
    for _ in range(20):
        sm.on_row(good(), t, stamp=t - 0.5)
        if stop is None and tuple(sm.command(t)) == (0.0, 0.0):
            stop = t
        t += DT
    assert sm.state == RowState.SAFE_STOP
    assert stop - last_good <= 0.3 + DT + 1e-9


def test_rows_from_the_future_are_stale_too():
    sm = machine(max_age=0.25)
    run(sm, [good()] * 3)
    sm2 = machine(max_age=0.25)
    for k in range(5):
        sm2.on_row(good(), k * DT, stamp=k * DT + 1.0)
    assert sm.state == RowState.FOLLOWING and sm2.state == RowState.WAITING


def test_images_stop_zero_within_row_timeout_of_the_last_stamp():
    sm = machine(row_timeout=0.3)
    t = 0.0
    for _ in range(10):
        sm.on_row(good(), t, stamp=t - 0.15)  # 0.15 s pipeline latency
        t += DT
    assert sm.command(t) == FOLLOW
    last_stamp = t - DT - 0.15
    ticks = [last_stamp + 0.01 * k for k in range(100)]
    zero = next(x for x in ticks if x >= t and tuple(sm.command(x)) == (0.0, 0.0))
    assert zero - last_stamp == pytest.approx(0.3, abs=0.011)
    assert all(tuple(sm.command(x)) == (0.0, 0.0) for x in ticks if x >= zero)


def test_intermittent_rows_stop_the_robot():
    """One good row in 7 (or in 3) keeps nothing going: the share over the window decides."""
    for period in (7, 3):
        sm = machine()
        t = follow(sm)
        cmds = []
        for k in range(60):
            sm.on_row(good() if k % period == 0 else RowDetection.invalid(), t)
            cmds.append(sm.command(t))
            t += DT
        assert sm.state == RowState.SAFE_STOP, period
        assert all(tuple(c) == (0.0, 0.0) for c in cmds[-30:]), period
        assert "share" in sm.reason or "no good crop_row" in sm.reason


def test_the_robot_slows_down_as_the_share_falls():
    sm = machine(invalid_grace=1.0, stop_share=0.5, full_share=0.8, good_window=1.0)
    t = follow(sm)
    t, _ = run(sm, [good()] * 20, t)
    assert sm.command(t) == FOLLOW
    for k in range(40):                      # 2 good rows in 3: share 0.67
        sm.on_row(good() if k % 3 else RowDetection.invalid(), t)
        cmd = sm.command(t)
        t += DT
    assert sm.state == RowState.FOLLOWING
    scale = (sm.good_share - 0.5) / 0.3
    assert 0.3 < scale < 0.8
    assert cmd == pytest.approx((FOLLOW.v * scale, FOLLOW.omega * scale))


def test_fallback_anchor_rows_are_never_good():
    """shifts = 3 (every anchor band failed) is refused whatever the detector says."""
    sm = machine()
    fallback = good(shifts=3)
    assert fallback.valid and fallback.confidence == 0.9
    run(sm, [fallback] * 10)
    assert sm.state == RowState.WAITING and "fallback" in sm.last_problem
    t = follow(sm)
    run(sm, [fallback] * 20, t)
    assert sm.state == RowState.SAFE_STOP


def test_default_min_confidence_refuses_unconfident_rows():
    sm = RowStateMachine(controller=lambda det: FOLLOW)
    assert sm.params.min_confidence > 0.0
    weak = good()
    weak.confidence = 0.0
    run(sm, [weak] * 10)
    assert sm.state == RowState.WAITING and "confidence" in sm.last_problem


def test_shifted_rows_score_lower_and_count_only_right_after_full_rows():
    """A row shortened by its end in view (shifts 1-2) scores a lower confidence: good down to
    end_min_confidence within end_approach of the last good full row, never on its own."""
    sm = machine(min_confidence=0.3, end_min_confidence=0.02, end_approach=1.0)
    short = good(shifts=2)
    short.confidence = 0.05
    run(sm, [short] * 20)
    assert sm.state == RowState.WAITING and "confidence" in sm.last_problem  # alone: never
    t = follow(sm)                                  # full rows, then the end comes into view
    t, out = run(sm, [short] * 15, t)               # 0.75 s < end_approach: still good
    assert sm.state == RowState.FOLLOWING and out[-1] == FOLLOW
    run(sm, [short] * 10, t)                        # past end_approach: no longer good
    assert sm.state == RowState.SAFE_STOP


def test_end_of_row_is_confirmed_over_several_frames():
    sm = machine(exit_confirm_frames=3)
    t = follow(sm)
    t, _ = run(sm, [eor(), eor(), good(), eor(), eor(), good()], t)  # never 3 in a row
    assert sm.state == RowState.FOLLOWING
    stale = eor()
    for _ in range(3):
        sm.on_row(stale, t, stamp=t - 1.0)   # stale EORs confirm nothing
        t += DT
    assert sm.state == RowState.FOLLOWING
    run(sm, [eor()] * 3, t)
    assert sm.state == RowState.EXITING


def _scan_like_end_of_row(raw_eors, shifts_of):
    """Detections as the triangle scan and the EOR filter report a row's end coming down the
    image: shifts 1-2 while an anchor band still finds the row, then shifts 3 (every band
    failed, the end of row in [2h, 3h]) without a row to follow."""
    from croprow_ros1.perception.eor import EndOfRowFilter

    flt, out = EndOfRowFilter(), []
    for raw in raw_eors:
        n = shifts_of(raw)
        det = good(shifts=n) if n < 3 else RowDetection.invalid(shifts=3)
        det.eor_raw = raw
        out.append(flt.update(det))
    return out


def test_a_real_end_of_row_sequence_exits():
    """The filtered EOR lags the raw one by ~4 frames: the shifts-3 frames before it reaches the
    band hold the follow twist (end_hold) instead of stopping the robot."""
    sm = machine()
    t = follow(sm)
    raws = [60.0 + 8.0 * k for k in range(40)]           # the end comes down 8 px a frame
    dets = _scan_like_end_of_row(raws, lambda y: 1 if y < 102.4 else 2 if y < 204.8 else 3)
    states = []
    for det in dets:
        sm.on_row(det, t)
        sm.command(t)
        states.append(sm.state)
        t += DT
        if sm.state == RowState.EXITING:
            break
    assert sm.state == RowState.EXITING, [tr.reason for tr in sm.transitions]
    assert RowState.SAFE_STOP not in states
    # sudden shifts-3 frames after full rows (a photo, an occlusion) are no end of row
    sm2 = machine()
    t = follow(sm2)
    run(sm2, _scan_like_end_of_row([250.0] * 12, lambda y: 3), t)
    assert sm2.state == RowState.SAFE_STOP
    assert all(tr.target != RowState.EXITING for tr in sm2.transitions)


def test_exiting_needs_a_recent_good_row():
    """EOR flags on invalid rows, long after the last good row, do not start the exit."""
    sm = machine(invalid_grace=0.3, stop_share=0.0, full_share=0.0)
    t = follow(sm)
    run(sm, [eor(valid=False)] * 10, t + 0.35)
    assert sm.state != RowState.EXITING
    assert all(tr.target != RowState.EXITING for tr in sm.transitions)


def test_false_end_of_row_aborts_back_to_following():
    sm = machine(abort_frames=3)
    t = follow(sm)
    t, _ = run(sm, [eor()] * 3, t)
    assert sm.state == RowState.EXITING
    t, _ = run(sm, [headland(), good(shifts=1), good(), good()], t)  # not 3 full rows yet
    assert sm.state == RowState.EXITING
    t, out = run(sm, [good()] * 3, t)
    assert sm.state == RowState.FOLLOWING and "false end of row" in sm.reason
    assert out[-1] == FOLLOW
    # the detector's EOR filter lags (it forgets after a few quiet frames): full rows that still
    # carry its in-band value do not start the exit again
    lagging = good()
    lagging.eor_detected, lagging.eor_filtered = True, 250.0
    run(sm, [lagging] * 6, t)
    assert sm.state == RowState.FOLLOWING


def test_exit_is_bounded_by_distance_without_odometry():
    sm = machine(exit=ExitParams(past_end=0.0, distance=1.0, duration=60.0))
    t = follow(sm)
    t, _ = run(sm, [eor()] * 3, t)
    t0 = t - DT
    while sm.state == RowState.EXITING and t < t0 + 10:
        sm.on_row(headland(), t)
        sm.command(t)
        t += DT
    assert sm.state == RowState.HALTED
    # 1 m at 0.5 m/s (v*t of the commands)
    assert t - DT - t0 == pytest.approx(2.0, abs=2 * DT)
    assert sm.exit_distance == pytest.approx(1.0, abs=0.5 * DT + 1e-9)


def test_exit_distance_follows_the_wheel_odometry():
    sm = machine(exit=ExitParams(past_end=0.0, distance=1.0, duration=60.0), odom_timeout=0.5)
    t = follow(sm)
    t, _ = run(sm, [eor()] * 3, t)
    t0, x = t - DT, 0.0
    sm.on_odom(x, 0.0, t0)
    while sm.state == RowState.EXITING and t < t0 + 10:
        x += 1.0 * DT                    # the wheels say 1 m/s (v = 0.5 commanded)
        sm.on_odom(x, 0.0, t)
        sm.on_row(headland(), t)
        sm.command(t)
        t += DT
    assert sm.state == RowState.HALTED and t - DT - t0 == pytest.approx(1.0, abs=2 * DT)
    # odometry that stops coming is not trusted: v*t takes over
    sm2 = machine(exit=ExitParams(past_end=0.0, distance=1.0, duration=60.0), odom_timeout=0.5)
    t = follow(sm2)
    t, _ = run(sm2, [eor()] * 3, t)
    t0 = t - DT
    sm2.on_odom(0.0, 0.0, t0)
    while sm2.state == RowState.EXITING and t < t0 + 10:
        sm2.on_row(headland(), t)
        sm2.command(t)
        t += DT
    assert sm2.state == RowState.HALTED and t - DT - t0 == pytest.approx(2.5, abs=3 * DT)


def test_exit_times_out_at_duration_when_standing_still():
    sm = machine(exit=ExitParams(past_end=0.0, distance=5.0, duration=1.0))
    t = follow(sm)
    t, _ = run(sm, [eor()] * 3, t)
    run(sm, [headland()] * 25, t)
    assert sm.state == RowState.HALTED and sm.exit_distance < 5.0


floats = st.floats(allow_nan=True, allow_infinity=True)
detections = st.one_of(
    st.none(),
    st.builds(RowDetection, valid=st.booleans(), anchor_x=floats, anchor_y=floats,
              bottom_x=floats, bottom_y=floats, heading_error_rad=floats, lateral_offset_px=floats,
              shifts=st.integers(0, 3), eor_detected=st.booleans(), eor_filtered=floats,
              confidence=floats))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(detections, st.floats(0.0, 0.5), floats, floats,
                          st.one_of(st.none(), floats), floats), max_size=60))
def test_any_input_sequence_gives_finite_bounded_twists(steps):
    sm = RowStateMachine(StateMachineParams(acquire_frames=1, exit=ExitParams(duration=0.5)))
    t = 0.0
    for det, dt, v, omega, age, odom_x in steps:
        t += dt
        sm.on_follow(v, omega, t)
        sm.on_odom(odom_x, 0.0, t)
        sm.update(det, t, None if age is None else t - age)
        cmd = sm.command(t)
        assert math.isfinite(cmd.v) and math.isfinite(cmd.omega)
        assert abs(cmd.v) <= 1.0 and abs(cmd.omega) <= 2.0
        if sm.state in (RowState.WAITING, RowState.HALTED, RowState.SAFE_STOP):
            assert tuple(cmd) == (0.0, 0.0)


def _drive(sm, script, t0, odom=True):
    """Feed ``script`` (one detection per tick, odometry driving along x at the command's v);
    return [(state, v, omega)] per tick."""
    t, x, y, yaw, out = t0, 0.0, 0.0, 0.0, []
    for det in script:
        if odom:
            sm.on_odom(x, y, t, yaw=yaw)
        sm.update(det, t)
        cmd = sm.command(t)
        out.append((sm.state, round(cmd.v, 9), round(cmd.omega, 9)))
        x += cmd.v * DT * math.cos(yaw)
        y += cmd.v * DT * math.sin(yaw)
        yaw += cmd.omega * DT
        t += DT
    return out


@pytest.mark.parametrize("odom", [True, False])
@pytest.mark.parametrize("field_rows", [1, 2])
def test_reset_is_a_clean_start_whatever_state_it_interrupts(odom, field_rows):
    """~reset mid-row, mid-exit or mid-turn leaves nothing behind: from then on the machine acts
    exactly as a new one given the same input (rows, end of row, headland, dropouts)."""
    later = ([good()] * 12 + [RowDetection.invalid()] * 3 + [good()] * 10 + [eor()] * 8
             + [headland()] * 200 + [good()] * 40)
    for before in ([good()] * 8,                                   # FOLLOWING
                   [good()] * 10 + [eor()] * 8 + [headland()] * 20,  # EXITING
                   [good()] * 10 + [eor()] * 8 + [headland()] * 200,  # after the exit
                   [good()] * 5 + [RowDetection.invalid()] * 40):  # SAFE_STOP
        used = machine(turn=TurnParams(rows=field_rows))
        _drive(used, before, 0.0, odom)
        t0 = 100.0
        used.reset(now=t0)
        assert used.state == RowState.WAITING
        fresh = machine(turn=TurnParams(rows=field_rows))
        fresh.reset(now=t0)
        assert _drive(used, later, t0 + DT, odom) == _drive(fresh, later, t0 + DT, odom)
        after = [[tuple(tr) for tr in m.transitions if tr[0] > t0] for m in (used, fresh)]
        assert after[0] == after[1] and len(after[0]) >= 3
