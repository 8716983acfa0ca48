"""RowReacquisition on its own: the approach after a headland turn and the next row's entry."""

from __future__ import annotations

import math

import pytest

from croprow_ros1.control import CameraIntrinsics, CameraMounting, StateMachineParams, Twist
from croprow_ros1.control.exit import wrap
from croprow_ros1.control.headland_turn import plan_turn, row_in_base_link
from croprow_ros1.control.params import TurnParams
from croprow_ros1.control.reacquisition import (
    ALIGN_LOOK_S,
    RowReacquisition,
    next_row_curvature,
)
from croprow_ros1.control.turn_in import TURN_IN_TOLERANCE_DEG
from croprow_ros1.perception.detection import RowDetection

MOUNT, CAM = CameraMounting(), CameraIntrinsics.d435i_640x480()
GEOMETRY = (CAM, MOUNT)  # the state machine's camera and mounting, passed on each row
PARAMS = StateMachineParams(turn=TurnParams(rows=2))


def row(bottom_x=256.0, top_x=256.0):
    return RowDetection.from_points(top_x, 0.0, bottom_x, 511.0, confidence=0.9)


def at_turn_end(kappa=0.0):
    """A re-acquisition one row over (left) from a row whose frame lies at (1, 2) turned 0.6 rad
    in odom, the robot at the turn's end facing back along the target row (odometry pose)."""
    plan = plan_turn((1.0, 2.0, 0.6), 1, -1.5, PARAMS.turn)
    acq = RowReacquisition(plan, PARAMS, kappa, now=0.0)
    return acq, plan.to_odom(plan.turn_x, plan.target_y, math.pi)


def test_the_target_row_bends_the_other_way_about_the_same_centre():
    assert next_row_curvature(1 / 40.0, 1, 0.5) == pytest.approx(-1 / 39.5)
    assert next_row_curvature(1 / 40.0, -1, 0.5) == pytest.approx(-1 / 40.5)
    assert next_row_curvature(-1 / 40.0, 1, 0.5) == pytest.approx(1 / 40.5)
    assert next_row_curvature(1 / 0.4, 1, 0.5) == 0.0             # the centre within a row
    assert next_row_curvature(1 / 40.0, 2, 0.5) == pytest.approx(-1 / 39.0)  # two rows over
    assert next_row_curvature(1.0, 1, 0.5) == pytest.approx(-2.0)
    assert next_row_curvature(2.0, 1, 0.5) == 0.0                 # on the centre itself
    assert next_row_curvature(0.0, 1, 0.5) == 0.0
    assert next_row_curvature(math.nan, 1, 0.5) == 0.0


def test_it_stands_reading_the_rows_direction_then_turns_onto_it_and_lays_the_line_along():
    acq, pose = at_turn_end()
    no_follow = (Twist(0.0, 0.0), -math.inf, -math.inf)
    assert acq.command(pose, 0.1, *no_follow) == Twist(0.0, 0.0)  # standing, reading
    # rows 4 deg to the robot's left on the ground (any good row: not the target's test)
    det = row(bottom_x=256.0, top_x=230.0)
    seen = row_in_base_link(det, CAM, MOUNT)[1]
    assert math.degrees(seen) == pytest.approx(4.0, abs=1.5)
    acq.on_row(det, False, False, pose, 0.05, -math.inf, *GEOMETRY)   # not a good row
    acq.on_row(det, True, False, None, 0.05, 0.05, *GEOMETRY)         # no fresh odometry
    assert acq.align_dirs == []
    for t in (0.1, 0.2, 0.3):
        assert acq.on_row(det, True, False, pose, t, t, *GEOMETRY) is None
    assert wrap(acq.align_yaw - pose[2] - seen) == pytest.approx(0.0, abs=1e-9)
    cmd = acq.command(pose, 0.4, *no_follow)
    assert cmd.v == 0.0 and cmd.omega > 0.0                        # on the spot, to the left
    assert not acq.take_detector_reset()                           # not before it is aligned
    turned = (pose[0], pose[1], pose[2] + seen - math.radians(TURN_IN_TOLERANCE_DEG) / 2)
    cmd = acq.command(turned, 0.6, *no_follow)                    # aligned: the approach
    assert not acq.aligning and cmd.v == pytest.approx(PARAMS.turn.acquire_speed)
    assert wrap(acq.approach_line.heading - math.pi - seen) == pytest.approx(0.0, abs=1e-9)
    _, e, herr = acq.approach_line.offset(*turned)                # through the robot's place
    assert e == pytest.approx(0.0, abs=1e-9)
    assert herr == pytest.approx(-math.radians(TURN_IN_TOLERANCE_DEG) / 2, abs=1e-9)
    assert acq.take_detector_reset() and not acq.take_detector_reset()  # once, after the turn


def test_without_a_direction_read_in_time_it_approaches_on_the_turns_line():
    acq, pose = at_turn_end()
    cmd = acq.command(pose, ALIGN_LOOK_S + 0.1, Twist(0.0, 0.0), -math.inf, -math.inf)
    assert not acq.aligning and cmd.v == pytest.approx(PARAMS.turn.acquire_speed)
    assert acq.approach_line.heading == math.pi and not acq.take_detector_reset()
    for t in (0.7, 0.8, 0.9):                                     # rows after it: too late
        acq.on_row(row(top_x=230.0), True, False, pose, t, t, *GEOMETRY)
    assert acq.align_yaw is None and acq.align_dirs == []


def test_consistent_aligned_rows_are_the_entry_unaligned_ones_steer_by_vision_only():
    acq, pose = at_turn_end()
    n = PARAMS.acquire_frames
    off = row(bottom_x=256.0 + 0.15 * 256, top_x=256.0 + 0.15 * 256)  # consistent, off base_link
    for k in range(n):
        assert acq.on_row(off, True, True, pose, 0.1 * k, 0.1 * k, *GEOMETRY) is None
    assert acq.locked and acq.streak == n
    follow = Twist(0.5, 0.3)
    cmd = acq.command(pose, 0.35, follow, 0.3, 0.3)
    k = PARAMS.turn.acquire_speed / follow.v
    assert (cmd.v, cmd.omega) == pytest.approx((follow.v * k, follow.omega * k))
    # a follow twist older than the last good row is not the rows': the approach line
    assert acq.command(pose, 0.35, follow, 0.3 - 0.5, 0.3) == acq.approach_line.command(*pose)
    # a row that is not the target's breaks the streak; within invalid_grace it stays locked
    assert acq.on_row(off, True, False, pose, 0.4, 0.3, *GEOMETRY) is None
    assert acq.streak == 0 and acq.locked
    assert acq.on_row(off, False, False, pose, 0.4 + PARAMS.invalid_grace, 0.3, *GEOMETRY) is None
    assert not acq.locked                                          # vision lost
    on = row(bottom_x=258.0, top_x=257.0)
    got = [acq.on_row(on, True, True, pose, 1.0 + 0.1 * k, 1.0 + 0.1 * k, *GEOMETRY)
           for k in range(n)]
    assert got[:-1] == [None] * (n - 1)
    assert got[-1].startswith("lateral -0.") and got[-1].endswith(f"over {n} rows")


def test_a_bent_target_row_is_entered_when_read_as_bent():
    from test_entry_bent_row import scanned_row  # the rendered row of a bent field

    det, _ = scanned_row(-40.0)
    straight, pose = at_turn_end(0.0)
    bent, _ = at_turn_end(-1 / 40.0)
    n = PARAMS.acquire_frames
    rows = [(det, True, True, pose, 0.1 * k, 0.1 * k, *GEOMETRY) for k in range(n)]
    assert [straight.on_row(*r) for r in rows] == [None] * n      # read straight: not aligned
    entry = [bent.on_row(*r) for r in rows][-1]
    assert entry is not None and entry.endswith("the row read as bent R -40 m as the last")
    # the straight reading, then the same less what the bent row reads under a robot on it
    lat, head = row_in_base_link(det, CAM, MOUNT)
    errors = bent.entry_errors(det, CAM, MOUNT)
    assert errors[:2] == (lat, head) and abs(errors[2]) < abs(lat)


def test_it_fails_beyond_the_acquire_distance_or_off_the_target_row_line():
    acq, pose = at_turn_end()
    assert acq.failure(pose) is None
    acq.distance = PARAMS.turn.acquire_distance + 0.01
    assert acq.failure(pose, "low confidence 0.10") == (
        f"re-acquisition failed: no row consistent with the target row and aligned within "
        f"{PARAMS.turn.acquire_distance:g} m (low confidence 0.10)")
    assert acq.failure(pose).endswith("(rows off the image centre)")
    acq, pose = at_turn_end()
    limit = PARAMS.turn.max_odom_error * PARAMS.turn.row_spacing
    c, s = math.cos(pose[2]), math.sin(pose[2])
    side = lambda d: (pose[0] - s * d, pose[1] + c * d, pose[2])  # noqa: E731 (left of travel)
    assert acq.failure(side(0.9 * limit)) is None
    assert acq.failure(side(1.1 * limit)) == (
        f"re-acquisition failed: odometry {1.1 * limit:+.2f} m off the target row line")
    assert acq.failure(None) is None                               # no pose: the watchdog's
