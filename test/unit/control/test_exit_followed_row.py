"""The line exit fits only the row the robot followed last: segments of another row (the robot
converged onto the neighbouring row, the tracker switched rows) or single false rows in the
history would tilt the fitted line between two rows."""

import math

import pytest
from test_exit_line import follow_to_end

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.exit import fit_row_line, followed_row_segments
from croprow_ros1.control.params import CameraIntrinsics, CameraMounting

MOUNT = CameraMounting()
CAM = CameraIntrinsics.d435i_640x480()


def seg(x, y, heading=0.0, length=0.5):
    return ((x, y), (x + length * math.cos(heading), y + length * math.sin(heading)))


def test_a_row_change_cuts_the_older_row():
    old = [seg(0.03 * i, 0.5) for i in range(40)]
    new = [seg(1.2 + 0.03 * i, 0.0) for i in range(30)]
    kept = followed_row_segments(old + new, 0.1)
    assert kept == new
    line = fit_row_line(kept)
    assert abs(line.y) < 1e-9 and abs(line.heading) < 1e-9


def test_single_false_rows_are_left_out_and_the_rest_kept():
    segs = [seg(0.03 * i, 0.002 * (i % 3)) for i in range(40)]
    segs[17] = seg(0.51, 0.35)          # one false row mid-row
    segs[-1] = seg(1.17, -0.4)          # and one in the last frame: not the reference
    kept = followed_row_segments(segs, 0.1)
    assert segs[17] not in kept and segs[-1] not in kept
    assert len(kept) == 38


def test_a_bend_is_kept_whole():
    r = 10.0  # a tight bend: the row's direction turns by 17 deg over the 3 m
    segs = []
    for i in range(100):
        a = 0.03 * i / r
        segs.append(seg(r * math.sin(a), r * (1 - math.cos(a)), a))
    assert followed_row_segments(segs, 0.1) == segs


def test_degenerate_input():
    assert followed_row_segments([], 0.1) == []
    one = [seg(0.0, 0.0)]
    assert followed_row_segments(one, 0.1) == one
    flat = [((0.0, 0.0), (0.0, 0.0))] * 3 + [seg(0.1, 0.0)]
    assert followed_row_segments(flat, 0.1) == [seg(0.1, 0.0)]


@pytest.mark.parametrize("jump", [0.1, None])
def test_the_exit_line_is_the_row_followed_last(jump):
    # the robot drives straight along y = 0; for its first 1.5 m the detector reports the
    # neighbouring row 0.45 m to the left (it had not converged), then the row under it (nearer
    # base_link: no row jump, test_row_jump.py)
    p = StateMachineParams(rate_hz=20.0, exit_confirm_frames=1,
                           exit=ExitParams(line_row_jump=jump or 1.0))
    sm = RowStateMachine(p, controller=lambda det: Twist(0.5, 0.0), mounting=MOUNT, camera=CAM)
    t = follow_to_end(sm, lambda x: 0.45 if x < 1.5 else 0.0, 4.0)
    x = 0.5 * t  # 0.025 m per 0.05 s: where the end-of-row frame was seen
    assert sm.state == RowState.EXITING
    if jump is None:  # both rows in one fit: a line between them, a degree and more off
        assert sm.exit_line is None or abs(math.degrees(sm.exit_line.heading)) > 1.0
    else:
        assert "tracking the row line" in sm.reason
        assert abs(sm.exit_line.heading) < math.radians(0.1)
        assert abs(sm.exit_line.offset(x, 0.0, 0.0)[1]) < 0.005
