"""The exit measured from the row's end on the ground (ExitParams.past_end): a camera that sees
farther starts the exit farther before the row's end and drives as far past it."""

from __future__ import annotations

import math

import pytest

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.exit import row_end_ahead
from croprow_ros1.control.ground import pixel_to_ground
from croprow_ros1.control.params import CameraIntrinsics, CameraMounting, TurnParams
from croprow_ros1.perception.detection import RowDetection

DT = 0.05
CAM = CameraIntrinsics.d435i_640x480()


def good():
    return RowDetection.from_points(250.0, 0.0, 260.0, 511.0, confidence=0.9)


def eor(value):
    det = RowDetection.from_points(250.0, 204.8, 260.0, 511.0, confidence=0.9, shifts=2)
    det.eor_detected, det.eor_filtered = True, value
    return det


def exit_length(mount: CameraMounting, past_end: float, eor_y: float = 230.0,
                distance: float = 3.0, rows: int = 1) -> tuple[float, RowStateMachine]:
    """Odometry path length [m] from the exit's start to its end (HALTED, or TURNING with
    ``rows`` > 1) at 0.5 m/s straight ahead."""
    sm = RowStateMachine(StateMachineParams(exit=ExitParams(distance=distance, duration=60.0,
                                                            past_end=past_end, mode="hold"),
                                            turn=TurnParams(rows=rows)),
                         controller=lambda det: Twist(0.5, 0.0), mounting=mount, camera=CAM)
    t, x = 0.0, 0.0
    for det in [good()] * 5 + [eor(eor_y)] * 3:
        sm.on_odom(x, 0.0, t, yaw=0.0)
        sm.on_row(det, t)
        sm.command(t)
        t += DT
        x += 0.5 * DT
    assert sm.state == RowState.EXITING
    x0 = x - 0.5 * DT
    while sm.state == RowState.EXITING and t < 60.0:
        sm.on_odom(x, 0.0, t, yaw=0.0)
        sm.on_row(RowDetection.invalid(shifts=2), t)
        sm.command(t)
        t += DT
        x += 0.5 * DT
    assert sm.state == (RowState.HALTED if rows == 1 else RowState.TURNING)
    return x - 0.5 * DT - x0, sm


def end_on_ground(mount: CameraMounting, y: float) -> float:
    return pixel_to_ground(CAM.cx, y, mount, CAM)[0]


@pytest.mark.parametrize("mount", [CameraMounting(), CameraMounting(height=1.4, tilt=math.radians(25.0),
                                                                   forward=0.3)])
def test_the_exit_ends_past_end_beyond_the_row_end_read_on_the_ground(mount):
    end = end_on_ground(mount, 230.0)
    length, sm = exit_length(mount, past_end=1.0)
    assert length == pytest.approx(end + 1.0, abs=0.05)
    assert sm.exit_target == pytest.approx(end + 1.0, abs=1e-6)
    assert f"the row's end {end:.2f} m ahead" in sm.transitions[-2].reason


def test_a_camera_that_sees_farther_drives_farther():
    low, _ = exit_length(CameraMounting(), past_end=1.0)
    high, _ = exit_length(CameraMounting(height=1.4, tilt=math.radians(25.0), forward=0.3), past_end=1.0)
    assert high > low + 1.0   # the high camera reads the same image row ~2 m farther ahead


def test_past_end_zero_drives_distance_whatever_the_camera():
    for mount in (CameraMounting(), CameraMounting(height=1.4, tilt=math.radians(25.0), forward=0.3)):
        length, sm = exit_length(mount, past_end=0.0, distance=2.0)
        assert length == pytest.approx(2.0, abs=0.05) and sm.exit_target == 2.0


def test_row_end_ahead_needs_a_finite_end_on_the_ground():
    mount = CameraMounting()
    assert row_end_ahead(eor(math.nan), mount, CAM) is None
    assert row_end_ahead(eor(-400.0), mount, CAM) is None   # above the horizon
    assert row_end_ahead(object(), mount, CAM) is None
    # an invalid row (the exit's frame is often one): its end of row still counts
    inv = RowDetection.invalid(shifts=3)
    inv.eor_filtered = 300.0
    assert row_end_ahead(inv, mount, CAM) == pytest.approx(end_on_ground(mount, 300.0))
    # the distance ahead depends on the image row alone (the camera pitches about its x axis)
    assert pixel_to_ground(40.0, 300.0, mount, CAM)[0] == pytest.approx(end_on_ground(mount, 300))
    # nearer image rows lie nearer on the ground
    assert row_end_ahead(eor(400.0), mount, CAM) < row_end_ahead(eor(230.0), mount, CAM)


@pytest.mark.parametrize("past_end", [0.0, 1.0])
def test_the_turn_places_the_row_ends_where_the_exit_measured_them(past_end):
    high = CameraMounting(height=1.4, tilt=math.radians(25.0), forward=0.3)
    length, sm = exit_length(high, past_end=past_end, rows=2)
    u = TurnParams().row_end_uncertainty
    # the row ends in the turn's row frame (origin: the robot at the exit's end), as near as
    # they may be: measured, past_end behind the robot; else the nominal row_end_ahead
    ahead = end_on_ground(high, 230.0) if past_end else TurnParams().row_end_ahead
    assert sm.plan is not None
    assert sm.plan.row_end_x == pytest.approx(ahead - length + u, abs=0.05)
