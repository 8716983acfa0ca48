"""A false end of row aborts the exit back to FOLLOWING on the same row: the next exit's row line
is fitted to the whole row followed, not only to the few frames since the abort (before, the
history was cleared when the first exit started). Seen in the lead's held-out fuzz (a wide-angle
camera, seed 2002), whose second exit still has no line: its two newest rows, at the row's end,
lean off the row before them and the followed-row cut keeps those two (docs/sim.md)."""

from __future__ import annotations

import math

from test_exit_abort_past_end import Drive, eor, good, headland, view_end

from croprow_ros1.control import ExitParams, RowState
from croprow_ros1.perception.detection import RowDetection


def slanted():
    """A row the network reads leaning (its end in view): another ground heading than good()'s."""
    return RowDetection.from_points(225.0, 0.0, 262.0, 511.0, confidence=0.9)


def line_drive() -> Drive:
    return Drive(exit=ExitParams(duration=60.0, mode="line"))


def exit_heading(frames) -> float:
    d = line_drive()
    for det in frames + [eor()] * 3:
        d.step(det)
    assert d.sm.state == RowState.EXITING and d.sm.exit_line is not None, d.sm.reason
    return d.sm.exit_line.heading


def test_the_exit_after_a_false_end_fits_the_whole_row():
    row = exit_heading([good()] * 80)
    lean = exit_heading([slanted()] * 8)
    assert abs(lean - row) > math.radians(1.0)      # the two reads differ on the ground
    d = line_drive()
    for det in [good()] * 80 + [eor()] * 3:         # 2 m of row, then its (false) end
        d.step(det)
    assert d.sm.state == RowState.EXITING
    d.until(0.5 * view_end(), headland)             # a gap under the camera
    for _ in range(3):                               # the rows beyond it: a false end
        d.step(good())
    assert d.sm.state == RowState.FOLLOWING and "false end of row" in d.sm.reason
    for det in [slanted()] * 5 + [eor()] * 3:        # the real end, read leaning
        d.step(det)
    assert d.sm.state == RowState.EXITING and d.sm.exit_line is not None, d.sm.reason
    assert abs(d.sm.exit_line.heading - row) < 0.3 * abs(lean - row)


def test_the_rows_history_ends_with_the_rows_exit():
    # nothing of this row is left for the next row's fit (a field plan's next row follows the
    # turn without a reset); kept while the exit runs (a false end may still bring it back)
    d = line_drive()
    for det in [good()] * 80 + [eor()] * 3:
        d.step(det)
    assert d.sm.state == RowState.EXITING and len(d.sm._row_memory) > 0
    d.until(99.0, headland)
    assert d.sm.state == RowState.HALTED and len(d.sm._row_memory) == 0


def test_the_history_is_bounded_by_distance():
    # a slow robot at a high frame rate: the window is metres, not a count of frames
    d = Drive(exit=ExitParams(duration=60.0, mode="line", line_curve_distance=1.0,
                              line_distance=0.5))
    for _ in range(200):                             # 5 m at 2.5 cm per frame
        d.step(good())
    xs = [q[0] for q, _ in d.sm._row_memory]
    assert xs and d.x - min(xs) <= 1.0 + 1e-9 and d.x - min(xs) > 0.9
