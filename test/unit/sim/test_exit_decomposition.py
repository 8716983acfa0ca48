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
