"""Row-end state machine: the reasons it gives (the node publishes them on row_state and in the
diagnostics), why a row is not good (``last_problem``), rows as loose objects, and the rules at
their documented bounds ("<=", ">=" as the module docstring and the parameters say), on a clock
of exact binary fractions (1/16 s ticks) so that a bound is met exactly."""

import math
from types import SimpleNamespace

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.perception.detection import RowDetection

DT = 1.0 / 16.0
FOLLOW = Twist(0.5, 0.2)


def good(shifts=0, confidence=0.9):
    return RowDetection.from_points(250.0, 0.0, 260.0, 511.0, confidence=confidence,
                                    shifts=shifts)


def eor(shifts=2):
    det = good(shifts=shifts)
    det.eor_detected, det.eor_filtered = True, 250.0
    return det


def machine(controller=True, **kw):
    return RowStateMachine(StateMachineParams(**kw),
                           controller=(lambda det: FOLLOW) if controller else None)


def feed(sm, dets, t=0.0):
    """One row per tick at t, t + DT, ...; returns the time of the next tick."""
    for det in dets:
        sm.on_row(det, t)
        sm.command(t)
        t += DT
    return t


def reasons(sm):
    return [(tr.source.value, tr.target.value, tr.reason) for tr in sm.transitions]


# ---- why a row is not good ----------------------------------------------------------------------
def test_last_problem_names_why_a_row_is_not_good():
    sm = machine(min_confidence=0.5, max_age=0.25)
    cases = [
        (None, "undecodable row"),
        (RowDetection.invalid(), "invalid row"),
        (SimpleNamespace(confidence=0.9), "invalid row"),          # no valid field at all
        (good(shifts=3), "row from the fallback anchor"),
        (good(confidence=0.1), "confidence 0.100 < 0.5"),
        (good(), ""),
    ]
    nan_row = good()
    nan_row.bottom_x = math.nan
    cases.append((nan_row, "non-finite row"))
    for field in ("anchor_x", "anchor_y", "bottom_y", "heading_error_rad", "lateral_offset_px"):
        det = good()
        setattr(det, field, math.inf)
        cases.append((det, "non-finite row"))
    for det, why in cases:
        assert sm.is_good(det) is (why == ""), why
        assert sm.last_problem == why
    # freshness is judged before: a stale row and a row without a usable stamp say so
    sm.on_row(good(), 10.0, stamp=9.5)
    assert sm.last_problem == "stale row (0.50 s old)"
    sm.on_row(good(), 10.0, stamp=math.nan)
    assert sm.last_problem == "row without a usable stamp"
    sm.on_row(good(), 10.0, stamp=10.5)
    assert sm.last_problem == "stale row (-0.50 s old)"


def test_a_row_missing_optional_fields_is_still_judged():
    # a loose object (a decoded message, a test double): missing shifts / confidence / eor
    # fields read as unknown, never as a good value, and never crash the machine
    base = dict(valid=True, anchor_x=250.0, anchor_y=0.0, bottom_x=260.0, bottom_y=511.0,
                heading_error_rad=0.02, lateral_offset_px=4.0)
    sm = machine(acquire_frames=1)
    assert not sm.is_good(SimpleNamespace(**base))                 # no confidence: unknown
    assert sm.last_problem == "confidence nan < 0.3"
    for k in base:
        if k != "valid":
            row = SimpleNamespace(**{**base, "confidence": 0.9})
            delattr(row, k)
            assert not sm.is_good(row) and sm.last_problem == "non-finite row", k
    row = SimpleNamespace(**base, confidence=0.9)                   # no shifts: a full row
    assert sm.on_row(row, 0.0) == RowState.FOLLOWING
    assert sm.command(0.0) == FOLLOW
    # without shifts / eor fields nothing counts as the end of the row
    assert not sm.eor_in_band(row)
    row.eor_detected = True
    assert not sm.eor_in_band(row)                                 # no shifts, no eor_filtered
    row.shifts = 1
    assert not sm.eor_in_band(row)                                 # still no eor_filtered
    row.eor_filtered = 250.0
    assert sm.eor_in_band(row)
    # the shifted row's low-confidence allowance needs shifts 1 or 2
    sm2 = machine(min_confidence=0.5, end_min_confidence=0.05)
    feed(sm2, [good()] * 3)
    low = SimpleNamespace(**base, confidence=0.2)
    assert not sm2.is_good(low)
    for s, ok in ((0, False), (1, True), (2, True), (3, False)):
        low.shifts = s
        assert sm2.is_good(low) is ok, s


def test_eor_in_band_needs_the_flag_a_shifted_frame_and_a_finite_filter():
    sm = machine()
    assert not sm.eor_in_band(None)
    for s, ok in ((0, False), (1, True), (2, True), (3, True)):
        assert sm.eor_in_band(eor(shifts=s)) is ok, s
    det = eor()
    det.eor_detected = False
    assert not sm.eor_in_band(det)
    det.eor_detected = 1                                           # only True (or np.bool_ True)
    assert not sm.eor_in_band(det)
    det = eor()
    det.eor_filtered = math.nan
    assert not sm.eor_in_band(det)


# ---- the reasons of the transitions -------------------------------------------------------------
def test_the_reasons_of_a_row_from_acquisition_to_its_halt():
    sm = machine(exit=ExitParams(past_end=0.0, duration=1.0, distance=50.0), exit_confirm_frames=2)
    t = feed(sm, [good()] * 3)
    t = feed(sm, [good(shifts=1)] + [eor()] * 2, t)
    assert sm.state == RowState.EXITING
    while sm.state == RowState.EXITING:
        sm.on_row(RowDetection.invalid(shifts=3), t)
        sm.command(t)
        t += DT
    got = reasons(sm)
    assert got[0] == ("WAITING", "FOLLOWING", "row acquired")
    assert got[1] == ("FOLLOWING", "EXITING",
                      "end of row (omega_EOR=+0.200 rad/s, 2 frames)")
    assert got[2] == ("EXITING", "HALTED", "exit done: 1 s")
    sm.reset(t)
    assert reasons(sm)[-1] == ("HALTED", "WAITING", "reset")
    sm.reset(t)                                                    # WAITING -> WAITING: no entry
    assert len(sm.transitions) == 4


def test_the_exit_ends_at_its_distance_with_the_distance_in_the_reason():
    sm = machine(exit=ExitParams(past_end=0.0, duration=100.0, distance=0.5), exit_confirm_frames=1)
    t = feed(sm, [good()] * 3 + [good(shifts=1), eor()])
    assert sm.state == RowState.EXITING
    x = 0.0
    while sm.state == RowState.EXITING and x < 2.0:
        sm.on_odom(x, 0.0, t, yaw=0.0)
        sm.on_row(RowDetection.invalid(shifts=3), t)
        sm.command(t)
        t, x = t + DT, x + 0.125                                   # exact steps: 0.5 m at 4
    assert sm.state == RowState.HALTED and sm.exit_distance == 0.5
    assert sm.reason == "exit done: 0.50 m"


def test_the_reasons_of_the_safe_stops_and_the_recoveries():
    # stale rows
    sm = machine(row_timeout=0.25)
    t = feed(sm, [good()] * 3)
    sm.command(t + 0.5)
    assert reasons(sm)[-1] == ("FOLLOWING", "SAFE_STOP", "no fresh crop_row for 0.25 s")
    t = feed(sm, [good()], t + 0.5)
    assert sm.state == RowState.SAFE_STOP                          # recover_frames 2
    feed(sm, [good()], t)
    assert reasons(sm)[-1] == ("SAFE_STOP", "FOLLOWING", "good rows again")
    # no good row for the grace, with the last problem
    sm = machine(invalid_grace=0.25, stop_share=0.0, full_share=0.0)
    t = feed(sm, [good()] * 3)
    t = feed(sm, [good(confidence=0.1)] * 8, t)
    assert reasons(sm)[-1] == ("FOLLOWING", "SAFE_STOP",
                               "no good crop_row for 0.25 s (last: confidence 0.100 < 0.3)")
    # the share below stop_share
    sm = machine(invalid_grace=5.0, stop_share=0.5, good_window=1.0)
    t = feed(sm, [good()] * 3)
    t = feed(sm, [good()] + [RowDetection.invalid()] * 3, t)
    assert sm.state == RowState.FOLLOWING                          # 4 of 7
    t = feed(sm, [good()] + [RowDetection.invalid()] * 3, t)       # 5 of 11
    assert reasons(sm)[-1] == ("FOLLOWING", "SAFE_STOP",
                               "good-row share 0.45 < 0.5 over 1 s (last: invalid row)")
    # no follow twist (external follow)
    sm = machine(controller=False, follow_timeout=0.25, invalid_grace=5.0)
    t = feed(sm, [good()] * 8)
    assert reasons(sm)[-1] == ("FOLLOWING", "SAFE_STOP", "no follow twist for 0.25 s")


def test_waiting_interrupted_goes_back_to_waiting_on_the_next_fresh_row():
    sm = machine(row_timeout=0.25, acquire_frames=5)
    t = feed(sm, [good()] * 2)
    sm.command(t + 0.5)
    assert reasons(sm)[-1] == ("WAITING", "SAFE_STOP", "no fresh crop_row for 0.25 s")
    # a stale row resumes nothing; a fresh one (even invalid) resumes waiting
    sm.on_row(good(), t + 0.5, stamp=t)
    assert sm.state == RowState.SAFE_STOP
    sm.on_row(RowDetection.invalid(), t + 0.5)
    assert reasons(sm)[-1] == ("SAFE_STOP", "WAITING", "crop_row again")
    # before any row at all, WAITING has nothing to time out
    fresh = machine(row_timeout=0.25)
    for k in range(20):
        fresh.command(k * DT)
    assert fresh.state == RowState.WAITING and not fresh.transitions


def test_the_clock_jumping_back_says_so():
    sm = machine()
    t = feed(sm, [good()] * 3)
    sm.on_row(good(), t - 5.0)
    assert reasons(sm)[-1] == ("FOLLOWING", "WAITING", "clock jumped back")
    assert sm.transitions[-1].time == t - 5.0
    # the machine goes on from the new time: rows at t - 5 + k DT acquire again
    feed(sm, [good()] * 3, t - 5.0 + DT)
    assert sm.state == RowState.FOLLOWING
    # a jump back within a microsecond is jitter, not a jump; so are the node's callbacks out of
    # order (each reads the clock, then waits for the lock): 0.2 s behind the newest time
    t2 = sm._now
    sm.on_row(good(), t2 - 5e-7)
    assert sm.state == RowState.FOLLOWING
    sm.on_follow(0.5, 0.0, t2 - 0.2)
    sm.on_row(good(), t2 - 0.01)
    assert sm.state == RowState.FOLLOWING and sm.transitions[-1].target == RowState.FOLLOWING
    sm.on_row(good(), t2 - 0.3)
    assert reasons(sm)[-1] == ("FOLLOWING", "WAITING", "clock jumped back")


# ---- the documented bounds ----------------------------------------------------------------------
def test_a_row_exactly_max_age_old_is_fresh():
    sm = machine(max_age=0.25, acquire_frames=3)
    for k in range(3):
        sm.on_row(good(), 1.0 + k * DT, stamp=1.0 + k * DT - 0.25)
    assert sm.state == RowState.FOLLOWING
    sm = machine(max_age=0.25, acquire_frames=3)
    for k in range(3):
        sm.on_row(good(), 1.0 + k * DT, stamp=1.0 + k * DT - 0.3125)
    assert sm.state == RowState.WAITING


def test_a_row_at_exactly_min_confidence_is_good():
    sm = machine(min_confidence=0.5, end_min_confidence=0.25)
    assert sm.is_good(good(confidence=0.5)) and not sm.is_good(good(confidence=0.4375))
    # a shifted row at exactly end_min_confidence counts, right after a full row
    feed(sm, [good()] * 3)
    assert sm.is_good(good(shifts=1, confidence=0.25))
    assert not sm.is_good(good(shifts=1, confidence=0.1875))


def test_a_shifted_row_counts_up_to_exactly_end_approach_after_the_last_full_row():
    sm = machine(min_confidence=0.5, end_min_confidence=0.25, end_approach=1.0)
    t = feed(sm, [good()] * 3)                      # last full row at 2 DT
    low = good(shifts=1, confidence=0.3)
    sm.on_row(low, 2 * DT + 1.0)
    assert sm.last_problem == ""
    sm.on_row(low, 2 * DT + 1.0 + DT)
    assert sm.last_problem == "confidence 0.300 < 0.5"
    assert t == 3 * DT


def test_acquiring_needs_exactly_acquire_frames_and_a_share_of_exactly_stop_share():
    sm = machine(acquire_frames=4)
    feed(sm, [good()] * 3)
    assert sm.state == RowState.WAITING
    feed(sm, [good()], 3 * DT)
    assert sm.state == RowState.FOLLOWING
    # share exactly stop_share (2 of 4 rows in the window) acquires
    sm = machine(acquire_frames=2, stop_share=0.5, good_window=10.0)
    feed(sm, [RowDetection.invalid(), RowDetection.invalid(), good(), good()])
    assert sm.good_share == 0.5 and sm.state == RowState.FOLLOWING


def test_the_share_window_keeps_rows_exactly_good_window_old():
    sm = machine(good_window=0.5)
    feed(sm, [RowDetection.invalid(), good()])     # at 0 and DT
    sm.command(0.5)                                 # the invalid row exactly 0.5 s old: kept
    assert sm.good_share == 0.5
    sm.command(0.5 + DT)                            # older: dropped
    assert sm.good_share == 1.0


def test_the_exit_confirmation_and_the_abort_need_exactly_their_frame_counts():
    sm = machine(exit_confirm_frames=3, abort_frames=3, exit=ExitParams(duration=50.0))
    t = feed(sm, [good()] * 3 + [good(shifts=1)] + [eor()] * 2)
    assert sm.state == RowState.FOLLOWING
    t = feed(sm, [eor()], t)
    assert sm.state == RowState.EXITING
    t = feed(sm, [good()] * 2, t)
    assert sm.state == RowState.EXITING
    feed(sm, [good()], t)
    assert reasons(sm)[-1] == ("EXITING", "FOLLOWING", "false end of row: 3 full rows ahead")


def test_the_exit_needs_a_good_row_with_its_end_in_view_within_exactly_end_hold():
    sm = machine(exit_confirm_frames=2, end_hold=0.5, invalid_grace=5.0, stop_share=0.0,
                 full_share=0.0)
    t = feed(sm, [good()] * 3 + [good(shifts=1)])   # the last good row at 3 DT
    flagged = eor()
    flagged.valid = False                            # the row itself not good
    sm.on_row(flagged, 3 * DT + 0.25)
    sm.on_row(flagged, 3 * DT + 0.5)                 # exactly end_hold after it: exits
    assert sm.state == RowState.EXITING and t == 4 * DT
    sm = machine(exit_confirm_frames=2, end_hold=0.5, invalid_grace=5.0, stop_share=0.0,
                 full_share=0.0)
    feed(sm, [good()] * 3 + [good(shifts=1)])
    sm.on_row(flagged, 3 * DT + 0.25)
    sm.on_row(flagged, 3 * DT + 0.5 + DT)
    assert sm.state == RowState.FOLLOWING
    # a good row whose end is not in view (shifts 0) never starts the exit
    sm = machine(exit_confirm_frames=2)
    feed(sm, [good()] * 3 + [eor(shifts=0)] * 2 + [flagged] * 3)
    assert sm.state != RowState.EXITING


def test_end_of_row_frames_hold_the_follow_twist_only_after_a_shifted_good_row():
    # frames of the row's end (shifts 3 with an eor_raw) right after good rows with the end in
    # view do not count in the share and stop the robot only after end_hold
    def end_frame():
        det = RowDetection.invalid(shifts=3)
        det.eor_raw = 300.0
        return det

    for last_shifts, hold in ((1, True), (2, True), (0, False)):
        sm = machine(invalid_grace=0.125, end_hold=0.5, exit_confirm_frames=99, row_timeout=2.0)
        t = feed(sm, [good()] * 3 + [good(shifts=last_shifts)])
        t = feed(sm, [end_frame()] * 4, t)          # 0.25 s > invalid_grace, < end_hold
        assert (sm.state == RowState.FOLLOWING) is hold, last_shifts
        if hold:
            assert sm.good_share == 1.0 and sm.command(t) == FOLLOW
            sm.command(3 * DT + 0.5)                 # exactly end_hold after the last good row
            assert sm.state == RowState.FOLLOWING
            sm.command(3 * DT + 0.5 + DT)            # no row since: the end was not confirmed
            assert sm.reason == "no good crop_row for 0.5 s (end of row not confirmed)"
    # an end frame without a measured end of row is a plain invalid row
    sm = machine(invalid_grace=0.125, end_hold=0.5)
    t = feed(sm, [good()] * 3 + [good(shifts=1)])
    feed(sm, [RowDetection.invalid(shifts=3)] * 4, t)
    assert sm.state == RowState.SAFE_STOP


def test_a_full_row_amid_the_rows_end_keeps_the_end_in_view_abort_frames_of_them_do_not():
    # a steep camera over maize 0.9 m before the row's end: shifted rows, one full-length row
    # (the network drew the row on into the headland), then the row's end in the exit band;
    # the exit used to wait for a shifted row after it, and the robot stopped short of the end
    def end_frame():
        det = RowDetection.invalid(shifts=3)
        det.eor_raw, det.eor_detected, det.eor_filtered = 300.0, True, 250.0
        return det

    for fulls, ends in ((1, True), (2, True), (3, False)):   # abort_frames 3 (default)
        sm = machine(exit_confirm_frames=3, invalid_grace=0.125, end_hold=0.5)
        t = feed(sm, [good()] * 3 + [good(shifts=2)] * 2 + [good()] * fulls)
        feed(sm, [end_frame()] * 2, t)                    # 0.125 s: within invalid_grace
        assert sm.state == RowState.FOLLOWING
        sm.on_row(end_frame(), t + 2 * DT)                # the third in the band, 0.19 s
        # the end in view: its frames hold, the exit starts; else (the rows went on) they are
        # invalid rows for longer than invalid_grace
        assert sm.state == (RowState.EXITING if ends else RowState.SAFE_STOP), fulls


def test_the_row_timeout_is_strict():
    sm = machine(row_timeout=0.25)
    feed(sm, [good()] * 3)                          # the last row at 2 DT
    sm.command(2 * DT + 0.25)
    assert sm.state == RowState.FOLLOWING
    sm.command(2 * DT + 0.25 + DT)
    assert sm.state == RowState.SAFE_STOP


def test_recovery_needs_exactly_recover_frames():
    sm = machine(row_timeout=0.25, recover_frames=3, good_window=0.5)
    t = feed(sm, [good()] * 3)
    sm.command(t + 1.0)
    assert sm.state == RowState.SAFE_STOP
    t = feed(sm, [good()] * 2, t + 1.0)
    assert sm.state == RowState.SAFE_STOP
    feed(sm, [good()], t)
    assert sm.state == RowState.FOLLOWING


def test_the_exit_clock_runs_to_exactly_its_duration():
    sm = machine(exit=ExitParams(past_end=0.0, duration=0.5, distance=50.0), exit_confirm_frames=1,
                 row_timeout=2.0)
    t = feed(sm, [good()] * 3 + [good(shifts=1), eor()])
    t0 = t - DT                                      # the exit started at the eor frame
    sm.command(t0 + 0.4375)
    assert sm.state == RowState.EXITING
    sm.command(t0 + 0.5)
    assert sm.state == RowState.HALTED and sm.reason == "exit done: 0.5 s"


def test_a_row_with_a_non_finite_shifts_field_is_no_row_and_no_crash():
    # a decoded message or a caller's row object with garbage in shifts: not good, the machine
    # goes on (int(nan) raised ValueError in on_row before)
    for bad in (math.nan, math.inf, -math.inf, "two"):
        sm = machine(acquire_frames=1)
        row = good()
        row.shifts = bad
        assert sm.on_row(row, 0.0) == RowState.WAITING
        assert sm.last_problem == "non-finite row"
        assert sm.on_row(good(), DT) == RowState.FOLLOWING      # share 1 of 2 = stop_share
