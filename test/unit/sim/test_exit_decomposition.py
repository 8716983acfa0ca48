"""sim-eval exit's decomposition of the displacement after the halt: the exit line's own error
against the true row, the robot's tracking on odometry and the odometry's drift add up to the
final offset, whatever the odometry frame's pose."""

import math

import pytest

from croprow_ros1.control.exit import RowLine
from croprow_ros1.sim.field import Field
from croprow_ros1.sim.loop import Frame, TrialResult, _to_frame, exit_decomposition
from croprow_ros1.sim.scenario import FieldConfig


def _trial(true0, odom0, line, true_end):
    fld = Field(FieldConfig(rows=3, row_length=6.0))
    end = Frame(10.0, true_end, 0.0, true_end[1], true_end[2], "HALTED", False, math.nan,
                math.nan, False, (0.0, 0.0), row=1)
    return fld, TrialResult(frames=[end], exit_start=(true0, odom0, line))


@pytest.mark.parametrize("odom0", [(0.0, 0.0, 0.0), (1.3, -2.0, 0.4)])
def test_the_parts_add_up_to_the_final_offset(odom0):
    true0 = (4.2, 0.004, 0.001)  # 1.8 m before the row's end
    # the exit line, given in the true frame: 1 cm left of the row at x = 4.2, 0.2 deg left
    lh = math.radians(0.2)
    line = RowLine(*_to_frame(odom0, true0, 4.2, 0.01, lh))
    true_end = (7.2, -0.02, -0.01)
    # the odometry drifted 0.5 cm to the left of the true halt pose (the robot thinks it is
    # 0.5 cm further left than it is): on odometry it sits 0.5 cm closer to a line left of it
    drift = 0.005
    odom_end = _to_frame(odom0, true0, 7.2, -0.02 + drift, -0.01)
    fld, tr = _trial(true0, odom0, line, true_end)
    d = exit_decomposition(tr, fld, odom_end)
    assert d.start_to_end == pytest.approx(1.8)
    assert d.start_lateral == pytest.approx(0.004)
    assert d.line_offset == pytest.approx(0.01 + 3.0 * math.tan(lh), abs=1e-5)
    assert d.line_heading == pytest.approx(lh, abs=1e-9)
    assert d.drift == pytest.approx(-drift, abs=1e-5)  # the true pose lies right of the odometry's
    assert d.line_offset + d.tracking + d.drift == pytest.approx(d.final, abs=1e-5)
    assert d.final == pytest.approx(-0.02)


def test_bent_line_judged_at_the_halt():
    # a line with a left bend up to x ~ 6, then straight on its tangent
    true0 = odom0 = (4.0, 0.0, 0.0)
    line = RowLine(4.0, 0.0, 0.0, 0.01, 2.0)
    fld, tr = _trial(true0, odom0, line, (7.0, 0.0, 0.0))
    d = exit_decomposition(tr, fld, (7.0, 0.0, 0.0))
    # at the halt (1 m past the arc): k s^2 / 2 + k s * 1 m = 0.02 + 0.02 m
    assert d.line_offset == pytest.approx(0.04, abs=5e-4)
    assert d.line_heading == pytest.approx(0.02, abs=1e-6)
    assert d.curvature == 0.01 and d.drift == pytest.approx(0.0, abs=1e-9)
    # a halt on the arc: k s^2 / 2 at s = 1 m
    fld, tr = _trial(true0, odom0, line, (5.0, 0.0, 0.0))
    d = exit_decomposition(tr, fld, (5.0, 0.0, 0.0))
    assert d.line_offset == pytest.approx(0.005, abs=5e-5)
    assert d.line_heading == pytest.approx(0.01, abs=1e-6)


def test_no_line_no_decomposition():
    fld, tr = _trial((4.0, 0.0, 0.0), (0.0, 0.0, 0.0), None, (7.0, 0.0, 0.0))
    assert exit_decomposition(tr, fld, (3.0, 0.0, 0.0)) is None


class _FalseEndMachine:
    """A state machine script: FOLLOWING, an exit on line A (frames 5-7) aborted by a false end
    of row, FOLLOWING again, the exit driven on line B (frames 12-19), HALTED."""

    A = RowLine(0.0, 0.30, 0.0)   # the aborted exit's line, 30 cm left of the row
    B = RowLine(0.0, 0.00, 0.0)   # the exit driven: the row itself

    def __init__(self, *a, **kw):
        self.k, self.transitions, self.exit_line = -1, [], None

    def on_odom(self, *a, **kw):
        pass

    def on_row(self, det, t):
        self.k += 1
        self.exit_line = self.A if 5 <= self.k < 12 else (self.B if self.k >= 12 else None)

    @property
    def state(self):
        from croprow_ros1.control.state_machine import RowState
        if 5 <= self.k < 8 or 12 <= self.k < 20:
            return RowState.EXITING
        return RowState.HALTED if self.k >= 20 else RowState.FOLLOWING

    def command(self, t):
        from croprow_ros1.control import Twist
        return Twist(0.0, 0.0) if self.k >= 19 else Twist(0.5, 0.0)

    def eor_in_band(self, det):
        return False


def test_an_exit_aborted_by_a_false_end_is_not_the_one_judged(monkeypatch):
    # (a script stands in for the state machine: the closed loop's false ends are rare and
    # depend on the network; the loop's bookkeeping is what is tested)
    from croprow_ros1.sim import loop
    from croprow_ros1.sim.scenario import scenario_from_dict

    monkeypatch.setattr(loop, "RowStateMachine", _FalseEndMachine)
    sc = scenario_from_dict({"start": {"lateral": [0.0, 0.0], "heading_deg": [0.0, 0.0]}})
    res = loop.run_trial(sc, 0, loop.make_perception("oracle"), "oracle", "p", "exit")
    assert res.exit_start[2] == _FalseEndMachine.B
    assert abs(res.exit.line_offset) < 0.01   # judged against line B (line A: 30 cm)
