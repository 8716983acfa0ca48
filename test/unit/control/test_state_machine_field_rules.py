"""Field plan of the state machine in an odometry frame that is neither at the origin nor along
x (the row frame must be found, not assumed), the reasons of its transitions, and its limits:
the turn timeout, the acquire distance and the odometry leaving the target row line."""

import math

import pytest
from test_state_machine_field import World as FieldWorld

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.headland_turn import row_in_base_link
from croprow_ros1.control.params import CameraMounting, TurnParams
from croprow_ros1.perception.detection import RowDetection

DT = 0.05
FOLLOW = Twist(0.5, 0.0)
START = (3.0, -2.0, math.radians(30.0))      # the robot's first pose in the odometry frame


def good(bottom_x=256.0, top_x=256.0):
    return RowDetection.from_points(top_x, 0.0, bottom_x, 511.0, confidence=0.9)


def eor():
    det = RowDetection.from_points(256.0, 204.8, 256.0, 511.0, confidence=0.9, shifts=2)
    det.eor_detected, det.eor_filtered = True, 250.0
    return det


def headland():
    return RowDetection.invalid(shifts=3)


class World(FieldWorld):
    """The machine with perfect unicycle odometry integrating its own commands, from START
    (``tick`` and ``until`` are test_state_machine_field's)."""

    def __init__(self, rows=2, mode="line", exit_distance=2.0, **turn):
        turn.setdefault("headland_depth", 4.0)
        self.sm = RowStateMachine(
            StateMachineParams(exit=ExitParams(past_end=0.0, distance=exit_distance, mode=mode),
                               turn=TurnParams(rows=rows, **turn)),
            controller=lambda det: FOLLOW)
        self.t, self.pose, self.cmd = 0.0, list(START), Twist(0.0, 0.0)
        self.states = []

    def to_exit_end(self):
        for _ in range(40):
            self.tick(good())
        assert self.sm.state == RowState.FOLLOWING
        for _ in range(3):
            self.tick(eor())
        assert self.sm.state == RowState.EXITING
        while self.sm.state == RowState.EXITING:
            self.tick(headland())


def _along_and_across(x, y):
    """(along, across) of an odometry point in the frame of the row the robot started on."""
    sx, sy, psi = START
    dx, dy = x - sx, y - sy
    return (dx * math.cos(psi) + dy * math.sin(psi), -dx * math.sin(psi) + dy * math.cos(psi))


@pytest.mark.parametrize("mode", ["line", "hold"])
def test_the_turn_is_planned_in_the_row_frame_found_on_odometry(mode):
    w = World(rows=3, mode=mode)
    w.to_exit_end()
    assert w.sm.state == RowState.TURNING and w.sm.turns == 1 and w.sm.rows_done == 1
    ox, oy, oh = w.sm.plan.origin
    # the row frame: along the row the robot drove (30 deg), on its line, level with the robot
    assert math.degrees(oh) == pytest.approx(30.0, abs=0.5)
    along, across = _along_and_across(ox, oy)
    robot_along, _ = _along_and_across(*w.pose[:2])
    assert abs(across) < 0.02
    assert along == pytest.approx(robot_along, abs=0.03)
    assert w.sm.reason.startswith("exit done: 2.0") and w.sm.reason.endswith(" (row 2 of 3)")
    assert "u turn left by 1 row" in w.sm.reason
    # the turn ends one row over to the left (+y of the row frame): on to the approach
    w.until(RowState.ACQUIRING, headland)
    assert w.sm.reason == f"turn done ({w.sm.plan.kind}): approaching the row +1 over"
    _, across = _along_and_across(*w.pose[:2])
    assert across == pytest.approx(0.5, abs=0.04)
    # the second turn: a count, and the row number in the reason
    w.until(RowState.FOLLOWING, good, limit=5.0)
    assert w.sm.reason.startswith("row 2 acquired after ")
    for _ in range(20):
        w.tick(good())
    for _ in range(3):
        w.tick(eor())
    w.until(RowState.TURNING, headland)
    assert w.sm.turns == 2 and w.sm.rows_done == 2 and w.sm.reason.endswith(" (row 3 of 3)")
    assert w.sm.target_step == w.sm.params.turn.step(2)


def test_the_last_row_of_a_one_row_plan_halts_without_a_field_suffix():
    w = World(rows=1)
    w.to_exit_end()
    assert w.sm.state == RowState.HALTED
    assert w.sm.reason.startswith("exit done: 2.0") and w.sm.reason.endswith(" m")
    assert w.sm.turns == 0 and w.sm.plan is None


def test_the_last_row_of_a_field_halts_with_the_field_done():
    w = World(rows=2)
    w.to_exit_end()
    w.until(RowState.ACQUIRING, headland)
    w.until(RowState.FOLLOWING, good, limit=5.0)
    for _ in range(20):
        w.tick(good())
    for _ in range(3):
        w.tick(eor())
    w.until(RowState.HALTED, headland)
    assert w.sm.reason.endswith(" m (row 2 of 2: field done)")


def test_an_exit_without_odometry_halts_with_the_reason():
    w = World(rows=2)
    for _ in range(40):
        w.tick(good(), odom=False)
    for _ in range(3):
        w.tick(eor(), odom=False)
    w.until(RowState.HALTED, headland, odom=False)
    assert w.sm.reason.endswith("; no headland turn: no fresh odometry through the exit")
    # odometry only at the exit's end (none while following): no row heading, no turn either
    w = World(rows=2)
    for _ in range(40):
        w.tick(good(), odom=False)
    for _ in range(3):
        w.tick(eor(), odom=False)
    w.until(RowState.HALTED, headland)
    assert w.sm.reason.endswith("; no headland turn: no fresh odometry through the exit")


def test_the_acquisition_halts_when_odometry_leaves_the_target_row_line():
    w = World(rows=2, max_odom_error=0.5)
    w.to_exit_end()
    w.until(RowState.ACQUIRING, headland)
    # odometry says the robot is 0.3 m (0.6 spacings) to the side of the target row line
    psi = w.sm.plan.origin[2]
    w.pose[0] -= 0.3 * math.sin(psi)
    w.pose[1] += 0.3 * math.cos(psi)
    w.tick(headland())
    assert w.sm.state == RowState.HALTED
    assert w.sm.reason.startswith("re-acquisition failed: odometry ")
    assert w.sm.reason.endswith(" m off the target row line")
    e = float(w.sm.reason.split("odometry ")[1].split(" m")[0])
    assert abs(e) == pytest.approx(0.3, abs=0.06)
    assert tuple(w.sm.command(w.t)) == (0.0, 0.0)


def test_the_acquisition_stays_on_a_target_row_line_within_max_odom_error():
    w = World(rows=2, max_odom_error=0.5)
    w.to_exit_end()
    w.until(RowState.ACQUIRING, headland)
    psi = w.sm.plan.origin[2]
    w.pose[0] -= 0.15 * math.sin(psi)                 # 0.3 spacings off: within the bound
    w.pose[1] += 0.15 * math.cos(psi)
    for _ in range(5):
        w.tick(headland())
    assert w.sm.state == RowState.ACQUIRING


def test_the_acquire_distance_bound_and_its_reason():
    w = World(rows=2, acquire_distance=1.0)
    w.to_exit_end()
    w.until(RowState.ACQUIRING, headland)
    w.until(RowState.HALTED, headland, limit=30.0)
    assert w.sm.reason == ("re-acquisition failed: no row consistent with the target row and "
                           "aligned within 1 m (invalid row)")
    # rows seen but none consistent: the last problem is '', the reason says the rows are off
    w = World(rows=2, acquire_distance=1.0)
    w.to_exit_end()
    w.until(RowState.ACQUIRING, headland)
    w.until(RowState.HALTED, lambda: good(bottom_x=256 + 0.6 * 256, top_x=256 + 0.55 * 256),
            limit=30.0)
    assert w.sm.reason.endswith("within 1 m (rows off the image centre)")


def test_the_turn_timeout_and_the_odometry_timeout_during_the_approach():
    w = World(rows=2, timeout=2.0)
    w.to_exit_end()
    w.until(RowState.HALTED, headland, limit=5.0)
    assert w.sm.reason == "headland turn and re-acquisition not done after 2 s"
    assert w.t - DT - w.sm._turn_started == pytest.approx(2.0, abs=1.5 * DT)
    # odometry stopping while ACQUIRING: SAFE_STOP saying so, resumed with odometry and rows
    w = World(rows=2)
    w.to_exit_end()
    w.until(RowState.ACQUIRING, headland)
    w.until(RowState.SAFE_STOP, headland, limit=1.0, odom=False)
    assert w.sm.reason == "no fresh odometry for 0.5 s during the re-acquisition"
    w.tick(headland())
    assert w.sm.state == RowState.SAFE_STOP                      # recover_frames 2
    w.tick(headland())
    assert w.sm.state == RowState.ACQUIRING
    assert w.sm.reason == "crop_row and odometry again: acquiring resumed"


def test_the_turn_resumes_only_with_fresh_odometry():
    w = World(rows=2)
    w.to_exit_end()
    for _ in range(int(1.0 / DT)):
        w.tick(headland(), odom=False)
    assert w.sm.reason == "no fresh odometry for 0.5 s during the turn"
    for _ in range(4):                                # rows again, odometry still missing
        w.tick(headland(), odom=False)
    assert w.sm.state == RowState.SAFE_STOP
    w.tick(headland())
    assert w.sm.state == RowState.TURNING
    assert w.sm.reason == "crop_row and odometry again: turning resumed"


def test_acquiring_steers_by_the_follow_twist_slowed_to_the_acquire_speed():
    follow = Twist(0.5, 0.3)
    sm_params = StateMachineParams(exit=ExitParams(past_end=0.0, distance=2.0),
                                   turn=TurnParams(rows=2, headland_depth=4.0))
    w = World(rows=2)
    w.sm = RowStateMachine(sm_params, controller=lambda det: follow)
    w.to_exit_end()
    w.until(RowState.ACQUIRING, headland)
    # a consistent but unaligned row: vision steers, on the follow path at acquire_speed
    for _ in range(4):
        w.tick(good(bottom_x=256 + 0.15 * 256, top_x=256 + 0.15 * 256))
    assert w.sm.state == RowState.ACQUIRING and w.sm.reacquisition.locked
    k = TurnParams().acquire_speed / follow.v
    assert w.cmd.v == pytest.approx(follow.v * k)
    assert w.cmd.omega == pytest.approx(follow.omega * k)


def test_the_entry_reason_gives_the_mean_errors_at_base_link():
    w = World(rows=2)
    w.to_exit_end()
    w.until(RowState.ACQUIRING, headland)
    # a row line 0.67 cm right of base_link and 0.07 deg off on the ground (camera geometry)
    w.until(RowState.FOLLOWING, lambda: good(bottom_x=259.0, top_x=257.0), limit=5.0)
    assert w.sm.reason.endswith("(lateral -0.7 cm, heading -0.07 deg at base_link over 3 rows)")


def test_the_entry_reads_rows_with_the_machines_camera_geometry_of_the_moment():
    # the node sets the machine's mounting from tf (and the camera from camera_info) at any
    # time: a re-acquisition under way reads its rows with the new one
    w = World(rows=2)
    w.to_exit_end()
    w.until(RowState.ACQUIRING, headland)
    w.sm.mounting = CameraMounting(height=1.3)
    row = good(bottom_x=259.0, top_x=257.0)
    lat, head = row_in_base_link(row, w.sm.camera, w.sm.mounting)
    assert round(100 * lat, 1) != -0.7                   # not the default mounting's reading
    w.until(RowState.FOLLOWING, lambda: row, limit=5.0)
    assert w.sm.reason.endswith(f"(lateral {100 * lat:+.1f} cm, heading {math.degrees(head):+.2f} "
                                "deg at base_link over 3 rows)")


def test_vision_lost_while_acquiring_needs_a_new_streak_to_steer_again():
    follow = Twist(0.5, 0.3)
    w = World(rows=2)
    w.sm = RowStateMachine(StateMachineParams(exit=ExitParams(past_end=0.0, distance=2.0),
                                              turn=TurnParams(rows=2, headland_depth=4.0)),
                           controller=lambda det: follow)
    w.to_exit_end()
    w.until(RowState.ACQUIRING, headland)
    off = lambda: good(bottom_x=256 + 0.15 * 256, top_x=256 + 0.15 * 256)  # noqa: E731
    k = TurnParams().acquire_speed / follow.v
    for _ in range(3):
        w.tick(off())
    assert w.sm.reacquisition.locked and w.cmd.omega == pytest.approx(follow.omega * k)
    # one invalid row (within invalid_grace): the next consistent row steers by vision again
    w.tick(headland())
    blind = abs(w.cmd.omega - follow.omega * k) > 0.05
    assert blind                                        # meanwhile: the approach line
    w.tick(off())
    assert w.cmd.omega == pytest.approx(follow.omega * k)
    # longer than invalid_grace without a good row: vision is lost, one row does not steer
    for _ in range(8):
        w.tick(headland())
    assert not w.sm.reacquisition.locked
    w.tick(off())
    assert abs(w.cmd.omega - follow.omega * k) > 0.05
    for _ in range(2):                                  # a full streak again: steering
        w.tick(off())
    assert w.cmd.omega == pytest.approx(follow.omega * k)


@pytest.mark.parametrize("samples,law", [(2, "decay"), (3, "hold")])
def test_the_hold_exit_needs_three_odometry_yaws_in_its_window(samples, law):
    sm = RowStateMachine(StateMachineParams(exit=ExitParams(past_end=0.0, mode="hold", distance=2.0),
                                            exit_confirm_frames=1, eor_omega_window=0.0),
                         controller=lambda det: FOLLOW)
    t, dets = 0.0, [good()] * 20 + [good(bottom_x=256.0, top_x=256.0)]
    for i, det in enumerate(dets):
        if i >= len(dets) - samples:
            sm.on_odom(0.0, 0.0, t, yaw=0.1)
        sm.on_row(det, t)
        t += DT
    last = eor()
    last.shifts = 1
    sm.on_row(last, t)
    assert sm.state == RowState.EXITING
    if law == "hold":
        assert sm.reason == "end of row (holding heading +5.73 deg on odometry, 1 frames)"
    else:
        assert sm.reason == "end of row (omega_EOR=+0.000 rad/s, 1 frames)"
