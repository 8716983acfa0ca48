"""After a false end of row the headland may have begun where the aborted exit measured the row's
end: the rows followed since were a gap's or the headland's (the U-Net's rows on bare soil,
wheel tracks), and nothing in one frame tells which. The robot stays within the headland counted
from that end (``turn.headland_depth`` less ``turn.row_end_uncertainty`` and ``turn.margin``, as
the turn counts it): following stops there (SAFE_STOP, nothing resumes), the next exit ends there,
its row line is fitted to the rows seen before that end, and the turn counts the headland from it.
In `sim-eval field` the robot had followed such rows 2-5 m into the headland and out of it
(`fp_short_headland` 4.57 m of a 2.5 m headland, `fq_headland3_dark` 4 crop crossings after a
turn planned from the headland's rows)."""

from __future__ import annotations

import math

import pytest
from test_exit_abort_past_end import Drive, end_ahead, eor, good, headland, view_end

from croprow_ros1.control import ExitParams, RowState
from croprow_ros1.control.headland_turn import plan_turn
from croprow_ros1.control.params import TurnParams
from croprow_ros1.perception.detection import RowDetection

TP = TurnParams()


def edge_x(end_x: float) -> float:
    """base_link's x at which the robot's front reaches the headland's edge (driving +x)."""
    return end_x + TP.headland_depth - TP.row_end_uncertainty - TP.margin - TP.body_length / 2


def false_end(d: Drive) -> float:
    """Follow, exit, abort on the rows beyond a gap; the row end the exit measured (x)."""
    for det in [good()] * 40 + [eor()] * 3:
        d.step(det)
    assert d.sm.state == RowState.EXITING
    end = d.x + end_ahead()
    d.until(0.5 * view_end(), headland)
    for _ in range(3):
        d.step(good())
    assert d.sm.state == RowState.FOLLOWING and "false end of row" in d.sm.reason
    return end


def test_following_stops_at_the_headland_edge_of_a_false_end():
    d = Drive()
    end = false_end(d)
    while d.sm.state == RowState.FOLLOWING and d.x < end + 10.0:
        d.step(good())                      # rows on and on: a gap's or the headland's
    assert d.sm.state == RowState.SAFE_STOP and "headland's edge" in d.sm.reason
    assert d.x == pytest.approx(edge_x(end), abs=0.03)
    for _ in range(20):                     # more good rows resume nothing
        d.step(good())
    assert d.sm.state == RowState.SAFE_STOP and d.sm.command(d.t).v == 0.0


def test_without_a_false_end_the_rows_are_followed_on():
    d = Drive()
    for _ in range(400):                    # 10 m of row, no exit
        d.step(good())
    assert d.sm.state == RowState.FOLLOWING


def test_the_next_exit_ends_at_that_edge():
    d = Drive()
    end = false_end(d)
    for det in [good()] * 40 + [eor()] * 3:  # 1 m on, then an end of row again
        d.step(det)
    assert d.sm.state == RowState.EXITING
    assert d.x + end_ahead() + 1.0 > edge_x(end) + 0.2  # the exit as measured goes beyond it
    d.until(99.0, headland)
    assert d.sm.state == RowState.HALTED
    assert d.x == pytest.approx(edge_x(end), abs=0.03)


def leaning():
    """The headland's rows read leaning (another ground heading than good()'s)."""
    return RowDetection.from_points(225.0, 0.0, 262.0, 511.0, confidence=0.9)


def exit_line_heading(frames, abort: bool) -> float:
    d = Drive(exit=ExitParams(duration=60.0, mode="line"))
    if abort:
        false_end(d)
    for det in frames + [eor()] * 3:
        d.step(det)
    assert d.sm.state == RowState.EXITING and d.sm.exit_line is not None, d.sm.reason
    return d.sm.exit_line.heading


def test_the_next_exit_fits_the_rows_before_the_false_end():
    row = exit_line_heading([good()] * 40, abort=False)       # the row driven
    lean = exit_line_heading([leaning()] * 40, abort=False)   # the leaning rows' own line
    assert abs(lean - row) > math.radians(0.5)
    # 1 m of leaning rows after the false end: the line is the row's driven before it
    assert exit_line_heading([leaning()] * 40, abort=True) == pytest.approx(row, abs=1e-6)


def test_a_turn_counts_the_headland_from_the_false_end():
    # the robot 1 m past the row ends, a 3 m headland: a U turn fits; counted from an end
    # measured 1.5 m before (behind the robot) it does not, and the plan says why
    ok = plan_turn((0.0, 0.0, 0.0), 1, -1.0, TP)
    assert ok.ok and ok.max_x <= ok.headland_x - TP.margin + 1e-9
    no = plan_turn((0.0, 0.0, 0.0), 1, -1.0, TP, headland_from=-2.5)
    assert not no.ok and "false end of row" in no.reason
    assert no.headland_x == pytest.approx(-2.5 - TP.row_end_uncertainty + TP.headland_depth)
    assert no.row_end_x == pytest.approx(ok.row_end_x)  # the wheels still clear the row ends
    # an end measured beyond the row ends changes nothing
    same = plan_turn((0.0, 0.0, 0.0), 1, -1.0, TP, headland_from=-0.5)
    assert same.ok and same.headland_x == ok.headland_x and same.turn_x == ok.turn_x
