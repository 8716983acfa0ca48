"""The false-end abort only while the camera still sees ground before the row's end
(StateMachineParams.abort_past_end).

A gap shorter than the camera's look-ahead shows its rows in the top band from the exit's start:
the exit aborts back to FOLLOWING. Rows first seen once the camera's nearest ground (the image's
bottom edge; by odometry) has passed the row's end measured on the ground at the exit's start are
the headland's (a network's false rows on bare soil with a few weeds, the next field): the exit
goes on and halts; an exit interrupted there resumes nothing."""

from __future__ import annotations

import math

import pytest

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.exit import row_end_ahead
from croprow_ros1.control.ground import pixel_to_ground
from croprow_ros1.control.params import CameraIntrinsics, CameraMounting, TurnParams
from croprow_ros1.perception.detection import RowDetection

DT = 0.05
V = 0.5
CAM = CameraIntrinsics.d435i_640x480()
EOR_Y = 230.0


def good():
    return RowDetection.from_points(250.0, 0.0, 260.0, 511.0, confidence=0.9)


def eor(value=EOR_Y):
    det = RowDetection.from_points(250.0, 204.8, 260.0, 511.0, confidence=0.9, shifts=2)
    det.eor_detected, det.eor_filtered = True, value
    return det


def headland():
    return RowDetection.invalid(shifts=2)


class Drive:
    """A robot driving straight at V with wheel odometry (``odom`` False: none, v*t)."""

    def __init__(self, mount=None, odom=True, **kw):
        kw.setdefault("exit", ExitParams(duration=60.0, mode="hold"))
        self.sm = RowStateMachine(StateMachineParams(**kw),
                                  controller=lambda det: Twist(V, 0.0),
                                  mounting=mount or CameraMounting(), camera=CAM)
        self.t, self.x, self.odom = 0.0, 0.0, odom
        self.states: list[RowState] = []

    def step(self, det):
        if self.odom:
            self.sm.on_odom(self.x, 0.0, self.t, yaw=0.0)
        self.sm.on_row(det, self.t)
        cmd = self.sm.command(self.t)
        self.states.append(self.sm.state)
        self.t += DT
        self.x += cmd.v * DT

    def to_exit(self):
        for det in [good()] * 5 + [eor()] * 3:
            self.step(det)
        assert self.sm.state == RowState.EXITING
        return self

    def until(self, distance: float, det_fn):
        """Rows from ``det_fn`` while EXITING up to ``distance`` of exit path."""
        while self.sm.state == RowState.EXITING and self.sm.exit_distance < distance:
            self.step(det_fn())
        return self


def end_ahead(mount=None) -> float:
    return pixel_to_ground(CAM.cx, EOR_Y, mount or CameraMounting(), CAM)[0]


def view_end(mount=None) -> float:
    """Exit distance at which the image's bottom edge reaches the measured row end."""
    near = pixel_to_ground(CAM.cx, CAM.height - 0.5, mount or CameraMounting(), CAM)[0]
    return end_ahead(mount) - near


def after_exit(d: Drive) -> list[RowState]:
    i = d.states.index(RowState.EXITING)
    return d.states[i:]


def test_rows_past_the_measured_end_do_not_abort_the_exit():
    end = view_end()
    assert 0.3 < end < end_ahead() - 0.5        # base_link still well before the row's end
    d = Drive().to_exit()
    assert d.sm.abort_limit == pytest.approx(end, abs=1e-9)
    d.until(end + 0.05, headland)               # the headland fills the camera's view
    assert d.sm.state == RowState.EXITING and d.sm.past_row_end
    d.until(99.0, good)                         # then "valid rows" on the bare headland
    assert d.sm.state == RowState.HALTED
    assert RowState.FOLLOWING not in after_exit(d)
    assert d.sm.exit_distance == pytest.approx(end_ahead() + 1.0, abs=0.05)  # past_end as ever
    assert "full rows seen with the camera's view past the row's end" in d.sm.reason
    assert "ignored" in d.sm.reason


def test_a_gap_shorter_than_the_look_ahead_still_aborts():
    end = view_end()
    d = Drive().to_exit()
    d.until(0.5 * end, headland)                # the gap under the camera
    assert not d.sm.past_row_end
    for _ in range(3):                          # the rows beyond the gap in the top band
        d.step(good())
    assert d.sm.state == RowState.FOLLOWING
    assert "false end of row" in d.sm.reason
    assert d.sm.exit_distance < end


def test_view_near_is_the_image_bottom_edge_on_the_ground():
    # independent of pixel_to_ground: the bottom edge's ray is tilt + atan((h - 0.5 - cy) / fy)
    # below the horizontal, from the camera at height h_c, forward of base_link
    m = CameraMounting()
    ray = m.tilt + math.atan((CAM.height - 0.5 - CAM.cy) / CAM.fy)
    sm = Drive().sm
    assert sm.view_near == pytest.approx(m.forward + m.height / math.tan(ray), abs=1e-6)
    assert 1.0 < sm.view_near < 1.1                       # the default D435i mounting
    low = CameraMounting(height=0.6, tilt=math.radians(50.0))
    ray = low.tilt + math.atan((CAM.height - 0.5 - CAM.cy) / CAM.fy)
    assert Drive(mount=low).sm.view_near == pytest.approx(low.forward + low.height / math.tan(ray),
                                                          abs=1e-6)


def test_the_limit_keeps_the_exit_start_geometry():
    # the node updates the camera pose (tf, live tuning) at any time: an exit keeps the view
    # edge of its start, measured with the same geometry as its end
    d = Drive().to_exit()
    limit = d.sm.abort_limit
    d.until(0.3, headland)
    d.sm.mounting = CameraMounting(height=1.4, tilt=math.radians(25.0))
    assert d.sm.view_near > 1.6                           # the new pose sees farther ahead
    assert d.sm.abort_limit == pytest.approx(limit) and not d.sm.past_row_end
    for _ in range(3):
        d.step(good())
    assert d.sm.state == RowState.FOLLOWING


@pytest.mark.parametrize("odom", [True, False])
def test_the_limit_is_the_measured_end_plus_abort_past_end(odom):
    end = view_end()
    for at, aborts in ((end + 0.3, True), (end + 0.6, False)):
        d = Drive(odom=odom, abort_past_end=0.5).to_exit()
        d.until(at, headland)
        assert d.sm.exit_distance == pytest.approx(at, abs=V * DT + 1e-9)
        for _ in range(3):
            d.step(good())
        assert (d.sm.state == RowState.FOLLOWING) == aborts, (at, d.sm.reason)


def test_without_a_ground_end_the_nominal_row_end_bounds_the_abort():
    # a camera tilted 5 deg reads the end of row near the horizon: no end on the ground
    mount = CameraMounting(tilt=math.radians(5.0))
    assert row_end_ahead(eor(), mount, CAM) is None
    d = Drive(mount=mount, turn=TurnParams(row_end_ahead=1.2),
              exit=ExitParams(duration=60.0, mode="hold", distance=3.0)).to_exit()
    assert d.sm.abort_limit == pytest.approx(1.2)
    d.until(1.3, headland)
    d.until(99.0, good)
    assert d.sm.state == RowState.HALTED and RowState.FOLLOWING not in after_exit(d)
    d2 = Drive(mount=mount, turn=TurnParams(row_end_ahead=1.2),
               exit=ExitParams(duration=60.0, mode="hold", distance=3.0)).to_exit()
    d2.until(1.0, headland)
    for _ in range(3):
        d2.step(good())
    assert d2.sm.state == RowState.FOLLOWING


def _stop_camera(d: Drive, seconds: float):
    """No CropRow for ``seconds`` (odometry goes on; the robot stops)."""
    for _ in range(int(seconds / DT)):
        d.sm.on_odom(d.x, 0.0, d.t, yaw=0.0)
        cmd = d.sm.command(d.t)
        d.states.append(d.sm.state)
        d.t += DT
        d.x += cmd.v * DT


def test_an_exit_interrupted_past_the_end_resumes_nothing():
    end = view_end()
    d = Drive().to_exit()
    d.until(end + 0.2, headland)
    _stop_camera(d, 0.5)
    assert d.sm.state == RowState.SAFE_STOP and "nothing resumes" in d.sm.reason
    for _ in range(20):                         # false rows in the headland
        d.step(good())
    assert d.sm.state == RowState.SAFE_STOP
    assert tuple(d.sm.command(d.t)) == (0.0, 0.0)
    d.sm.reset(d.t)
    assert d.sm.state == RowState.WAITING


def test_an_exit_interrupted_before_the_end_resumes_following_on_good_rows():
    end = view_end()
    d = Drive().to_exit()
    d.until(0.5 * end, headland)
    _stop_camera(d, 0.5)
    assert d.sm.state == RowState.SAFE_STOP
    for _ in range(20):                         # the good-row share recovers
        d.step(good())
        if d.sm.state != RowState.SAFE_STOP:
            break
    assert d.sm.state == RowState.FOLLOWING and d.sm.reason == "good rows again"
