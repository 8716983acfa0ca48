"""Field plan in the state machine: EXITING -> TURNING -> ACQUIRING -> FOLLOWING, HALTED after
the last row, and the safety rules of the turn (stale odometry or rows, failed re-acquisition,
a headland too shallow), on a simulated clock with kinematic odometry."""

import math

import pytest

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.params import TurnParams
from croprow_ros1.control.reacquisition import ALIGN_LOOK_S
from croprow_ros1.perception.detection import RowDetection

DT = 0.05
FOLLOW = Twist(0.5, 0.0)


def good(bottom_x=258.0, top_x=256.0):
    return RowDetection.from_points(top_x, 0.0, bottom_x, 511.0, confidence=0.9)


def eor():
    det = RowDetection.from_points(256.0, 204.8, 257.0, 511.0, confidence=0.9, shifts=2)
    det.eor_detected, det.eor_filtered = True, 250.0
    return det


def headland():
    return RowDetection.invalid(shifts=3)


class World:
    """The machine with perfect unicycle odometry integrating its own commands."""

    def __init__(self, rows=2, **turn):
        turn.setdefault("headland_depth", 4.0)
        self.sm = RowStateMachine(
            StateMachineParams(exit=ExitParams(distance=2.0), turn=TurnParams(rows=rows, **turn)),
            controller=lambda det: FOLLOW)
        self.t, self.pose, self.cmd = 0.0, [0.0, 0.0, 0.0], Twist(0.0, 0.0)
        self.states = []

    def tick(self, det, odom=True, row=True):
        sm = self.sm
        if odom:
            sm.on_odom(self.pose[0], self.pose[1], self.t, yaw=self.pose[2])
        if row:
            sm.on_row(det, self.t)
        self.cmd = sm.command(self.t)
        v, w = self.cmd
        self.pose[0] += v * DT * math.cos(self.pose[2])
        self.pose[1] += v * DT * math.sin(self.pose[2])
        self.pose[2] = math.atan2(math.sin(self.pose[2] + w * DT), math.cos(self.pose[2] + w * DT))
        self.t += DT
        if not self.states or self.states[-1] != sm.state:
            self.states.append(sm.state)
        return sm.state

    def until(self, state, det, limit=60.0, **kw):
        t_end = self.t + limit
        while self.sm.state != state and self.t < t_end:
            self.tick(det() if callable(det) else det, **kw)
        assert self.sm.state == state, (self.sm.state, self.sm.reason)

    def to_turning(self):
        for _ in range(40):
            self.tick(good())
        assert self.sm.state == RowState.FOLLOWING
        for _ in range(3):
            self.tick(eor())
        assert self.sm.state == RowState.EXITING
        self.until(RowState.TURNING, headland)


def test_two_rows_turn_reacquire_follow_and_halt_after_the_last():
    w = World(rows=2)
    w.to_turning()
    assert "u turn left by 1 row" in w.sm.reason and w.sm.plan.ok
    assert w.sm.rows_done == 1
    # the turn drives on odometry alone: rows are invalid headland frames meanwhile
    w.until(RowState.ACQUIRING, headland)
    _, y, yaw = w.pose
    assert y == pytest.approx(0.5, abs=0.04)          # one row over to the left
    assert abs(math.atan2(math.sin(yaw - math.pi), math.cos(yaw - math.pi))) < math.radians(4)
    # standing while it looks for the rows' direction, then (no row seen) slowly, straight
    # back along the target row
    w.tick(headland())
    assert tuple(w.cmd) == (0.0, 0.0)
    for _ in range(int(ALIGN_LOOK_S / DT) + 1):
        w.tick(headland())
    assert w.cmd.v == pytest.approx(TurnParams().acquire_speed)
    w.until(RowState.FOLLOWING, good, limit=5.0)
    assert "row 2 acquired" in w.sm.reason
    assert w.cmd.v == pytest.approx(0.5)               # full speed again
    # the second row's exit ends the plan: HALTED
    for _ in range(3):
        w.tick(eor())
    w.until(RowState.HALTED, headland)
    assert "row 2 of 2: field done" in w.sm.reason
    assert w.states == [RowState.WAITING, RowState.FOLLOWING, RowState.EXITING, RowState.TURNING,
                        RowState.ACQUIRING, RowState.FOLLOWING, RowState.EXITING, RowState.HALTED]
    w.tick(headland())
    assert tuple(w.cmd) == (0.0, 0.0)


def test_one_row_plan_halts_after_the_exit_as_before():
    w = World(rows=1)
    for _ in range(40):
        w.tick(good())
    for _ in range(3):
        w.tick(eor())
    w.until(RowState.HALTED, headland)
    assert RowState.TURNING not in w.states


def test_serpentine_alternates_the_turn_side():
    w = World(rows=3, row_step=-1)
    w.to_turning()
    assert "right by 1 row" in w.sm.reason
    w.until(RowState.ACQUIRING, headland)
    assert w.pose[1] == pytest.approx(-0.5, abs=0.04)
    w.until(RowState.FOLLOWING, good, limit=5.0)
    for _ in range(20):
        w.tick(good())
    for _ in range(3):
        w.tick(eor())
    w.until(RowState.TURNING, headland)
    assert "left by 1 row" in w.sm.reason             # travelling back: left again is -y
    y_row = w.sm.plan.origin[1]                       # the row line just left (odometry)
    w.until(RowState.ACQUIRING, headland)
    assert w.sm.plan.target_y == pytest.approx(0.5)
    assert w.pose[1] - y_row == pytest.approx(-0.5, abs=0.04)   # -y: left of travel along -x
    assert math.cos(w.pose[2]) > 0.99                 # facing +x again


def test_wrong_row_off_the_image_centre_is_never_acquired_and_stops_with_a_reason():
    w = World(rows=2)
    w.to_turning()
    w.until(RowState.ACQUIRING, headland)
    # a confident row whose bottom point lies 0.6 of the half width to the side: a neighbour
    w.until(RowState.HALTED, lambda: good(bottom_x=256 + 0.6 * 256, top_x=256 + 0.55 * 256),
            limit=30.0)
    assert "re-acquisition failed" in w.sm.reason and "3 m" in w.sm.reason
    assert RowState.FOLLOWING not in w.states[4:]
    w.tick(good())
    assert tuple(w.cmd) == (0.0, 0.0)


def test_no_row_at_all_after_the_turn_stops_within_the_acquire_distance():
    w = World(rows=2, acquire_distance=1.0)
    w.to_turning()
    w.until(RowState.ACQUIRING, headland)
    x0, y0 = w.pose[:2]
    w.until(RowState.HALTED, headland, limit=30.0)
    assert "re-acquisition failed" in w.sm.reason
    assert math.hypot(w.pose[0] - x0, w.pose[1] - y0) == pytest.approx(1.0, abs=0.05)


def test_unaligned_row_is_steered_onto_before_following():
    w = World(rows=2)
    w.to_turning()
    w.until(RowState.ACQUIRING, headland)
    # the target row, but 0.2 of the half width off: consistent, steered by vision, not yet
    # FOLLOWING (entry needs it within entry_max_offset)
    for _ in range(6):
        w.tick(good(bottom_x=256 + 0.2 * 256, top_x=256 + 0.2 * 256))
    assert w.sm.state == RowState.ACQUIRING
    assert w.cmd.v == pytest.approx(TurnParams().acquire_speed)
    w.until(RowState.FOLLOWING, good, limit=2.0)


def test_stale_odometry_during_the_turn_stops_and_resumes():
    w = World(rows=2)
    w.to_turning()
    for _ in range(int(3.0 / DT)):   # on to the turn point, into the first arc
        w.tick(headland())
        if abs(w.cmd.omega) > 0.1:
            break
    assert w.sm.state == RowState.TURNING and abs(w.cmd.omega) > 0.1
    for _ in range(int(1.0 / DT)):
        w.tick(headland(), odom=False)
    assert w.sm.state == RowState.SAFE_STOP and "odometry" in w.sm.reason
    assert tuple(w.cmd) == (0.0, 0.0)
    w.until(RowState.TURNING, headland, limit=1.0)
    assert "resumed" in w.sm.reason
    w.until(RowState.ACQUIRING, headland)
    assert w.pose[1] == pytest.approx(0.5, abs=0.04)   # the same plan, in the odometry frame


def test_camera_stream_stopping_during_the_turn_stops_the_robot():
    w = World(rows=2)
    w.to_turning()
    for _ in range(int(1.0 / DT)):
        w.tick(None, row=False)
    assert w.sm.state == RowState.SAFE_STOP and "crop_row" in w.sm.reason
    assert tuple(w.cmd) == (0.0, 0.0)


def test_headland_too_shallow_halts_with_the_reason():
    w = World(rows=2, headland_depth=1.0)
    for _ in range(40):
        w.tick(good())
    for _ in range(3):
        w.tick(eor())
    w.until(RowState.HALTED, headland)
    assert "no headland turn" in w.sm.reason and "headland" in w.sm.reason


def test_exit_without_odometry_cannot_turn():
    w = World(rows=2)
    for _ in range(40):
        w.tick(good(), odom=False)
    for _ in range(3):
        w.tick(eor(), odom=False)
    w.until(RowState.HALTED, headland, odom=False)
    assert "no fresh odometry" in w.sm.reason


def test_turn_timeout_halts():
    w = World(rows=2, timeout=2.0)
    w.to_turning()
    w.until(RowState.HALTED, headland, limit=5.0)
    assert "not done after 2 s" in w.sm.reason


def test_entry_is_metric():
    """A row line 0.045 of the half width off at the image bottom and the other way at the top
    (an image test of 0.05 of the half width admitted it) is 6.3 cm off base_link with 1.9 deg
    on the ground (the default camera): steered onto, not entered; an aligned one is entered."""
    crossed = lambda: good(bottom_x=256 + 0.045 * 256, top_x=256 - 0.045 * 256)  # noqa: E731
    w = World(rows=2)
    w.to_turning()
    w.until(RowState.ACQUIRING, headland)
    for _ in range(20):
        w.tick(crossed())
    assert w.sm.state == RowState.ACQUIRING
    w.until(RowState.FOLLOWING, lambda: good(bottom_x=256.5, top_x=255.5), limit=2.0)
    assert "cm" in w.sm.reason and "at base_link" in w.sm.reason


def test_acquisition_rejects_a_row_far_off_base_link():
    """A row seen slanted across the image after the turn (bottom 0.32 of the half width off,
    13.8 deg: within the image test) lies 35 cm off base_link on the ground (steering onto it
    took the robot to a neighbour): not the target row; a row 17 cm off (0.22 of the half
    width, where odometry may leave the robot) is."""
    w = World(rows=2)
    w.to_turning()
    w.until(RowState.ACQUIRING, headland)
    for _ in range(5):
        w.tick(good(bottom_x=175.0, top_x=300.0))
    assert w.sm.reacquisition.streak == 0 and w.sm.state == RowState.ACQUIRING
    w.tick(good(bottom_x=200.0, top_x=256.0))
    assert w.sm.reacquisition.streak == 1


def rows_seen(w, deg, row_y=1.0):
    """A row y = ``row_y`` (default the neighbour beyond the target row y = 0.5: not the target,
    parallel to it) seen from the robot while the rows truly run ``deg`` off the direction
    that the odometry believes (a turn's yaw error)."""
    from test_exit_line import seen
    x, y, yaw = w.pose    # driving back along -x: seen from the frame turned by pi
    back = math.atan2(math.sin(yaw - math.pi), math.cos(yaw - math.pi))
    return seen((-x, -y, back + math.radians(deg)), -row_y)


def off_rows_deg(w, deg):
    """The robot's true heading against the rows [deg]."""
    yaw = w.pose[2]
    return math.degrees(math.atan2(math.sin(yaw - math.pi), math.cos(yaw - math.pi))) + deg


@pytest.mark.parametrize("deg", [3.0, -10.0])
def test_the_approach_turns_on_the_spot_onto_the_rows_direction_first(deg):
    w = World(rows=2)
    w.to_turning()
    w.until(RowState.ACQUIRING, headland)
    assert abs(off_rows_deg(w, deg)) > 3.0          # the turn ended off the rows
    resets = w.sm.detector_resets                   # the turn's and the re-acquisition's
    assert resets == 2
    w.tick(rows_seen(w, deg))
    assert tuple(w.cmd) == (0.0, 0.0)              # standing: reading the rows' direction
    while w.sm.state == RowState.ACQUIRING and w.cmd.v == 0.0 and w.t < 60.0:
        w.tick(rows_seen(w, deg))
    assert w.cmd.v == pytest.approx(TurnParams().acquire_speed)
    assert abs(off_rows_deg(w, deg)) <= 1.2        # turned on the spot onto the rows
    assert w.sm.detector_resets == resets + 1      # the track seen turned off: reset again
    # the approach line lies along the rows now: straight on, no turning back to the old line
    for _ in range(10):
        w.tick(rows_seen(w, deg))
    assert abs(w.cmd.omega) < 0.05
    assert abs(off_rows_deg(w, deg)) <= 1.2


def test_rows_far_off_the_approach_line_are_not_taken_for_its_direction():
    w = World(rows=2)
    w.to_turning()
    w.until(RowState.ACQUIRING, headland)
    cmds = []
    for _ in range(int(ALIGN_LOOK_S / DT) + 2):
        w.tick(rows_seen(w, 25.0))                 # beyond ALIGN_MAX_DEG: a slanted row
        cmds.append(tuple(w.cmd))
    # it looked, standing, then drove the approach line (no turn on the spot)
    assert cmds[0] == (0.0, 0.0) and cmds[-1][0] == pytest.approx(TurnParams().acquire_speed)
    assert all(c == (0.0, 0.0) or c[0] > 0.0 for c in cmds)
