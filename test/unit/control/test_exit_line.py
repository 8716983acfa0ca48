"""Line exit: the row line fitted at the exit's start to the last good rows on the ground (camera
geometry + odometry pose) and tracked on odometry, so an offset or heading error left at the
exit's start is corrected instead of carried through the headland (the hold exit carries it)."""

import math

import numpy as np
import pytest

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.exit import RowLine, RowLineExit, fit_row_line, row_segment_on_ground
from croprow_ros1.control.geometry import row_line_pixels
from croprow_ros1.control.kinematics import arc_step
from croprow_ros1.control.params import CameraIntrinsics, CameraMounting
from croprow_ros1.perception.detection import RowDetection

MOUNT = CameraMounting()
CAM = CameraIntrinsics.d435i_640x480()


def seen(pose, row_y=0.0, mount=MOUNT, cam=CAM, **kw):
    """The ideal detection of the ground line Y = row_y from robot ``pose`` (world frame)."""
    ax, ay, bx, by = row_line_pixels(pose, row_y, mount, cam, 0.0, cam.height - 1.0)
    return RowDetection.from_points(ax, ay, bx, by, confidence=1.0, **kw)


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (2.0, 0.05, math.radians(3.0)),
                                  (1.0, -0.08, math.radians(-6.0))])
def test_segment_lies_on_the_row(pose):
    mount = CameraMounting(height=0.8, tilt=math.radians(42.0), forward=0.5)
    seg = row_segment_on_ground(seen(pose, 0.1, mount), mount, CAM, 0.5)
    assert seg is not None
    (x0, y0), (x1, y1) = seg
    assert math.hypot(x1 - x0, y1 - y0) == pytest.approx(0.5, abs=0.01)
    assert x1 > x0 > mount.forward  # near (bottom) -> far, ahead of the camera
    _x, y, yaw = pose
    for px, py in seg:  # base_link -> world: on the line Y = 0.1
        assert y + math.sin(yaw) * px + math.cos(yaw) * py == pytest.approx(0.1, abs=1e-6)


def test_segment_ends_at_the_rows_measured_end():
    det = seen((0.0, 0.0, 0.0))
    full = row_segment_on_ground(det, MOUNT, CAM, 10.0)
    det.eor_raw = 420.0  # the row ends low in the image
    cut = row_segment_on_ground(det, MOUNT, CAM, 10.0)
    assert cut[1][0] < full[1][0] - 0.5
    det.eor_raw = 509.0  # nothing of the row left on the ground
    assert row_segment_on_ground(det, MOUNT, CAM, 10.0) is None
    assert row_segment_on_ground(RowDetection.invalid(), MOUNT, CAM, 1.0) is None


def test_fit_recovers_the_line_in_travel_direction():
    rng = np.random.default_rng(0)
    psi, (cx, cy) = 2.5, (3.0, -1.0)
    u, n = np.array([math.cos(psi), math.sin(psi)]), np.array([-math.sin(psi), math.cos(psi)])
    segs = []
    for s in np.linspace(0.0, 3.0, 40):
        p0 = np.array([cx, cy]) + s * u + rng.normal(0, 0.003) * n
        p1 = p0 + 0.5 * u + rng.normal(0, 0.003) * n
        segs.append((tuple(p0), tuple(p1)))
    line = fit_row_line(segs)
    assert line.heading == pytest.approx(psi, abs=math.radians(0.2))
    _, e, _ = line.offset(cx, cy, psi)
    assert abs(e) < 0.003
    assert fit_row_line(segs[:2]) is None


def test_line_exit_law():
    ex = RowLineExit(0.5, RowLine(0.0, 0.0, 0.0), ExitParams(heading_gain=2.0,
                                                              line_lateral_gain=1.5))
    assert ex.command(0.0, (1.0, 0.0, 0.0)) == Twist(0.5, 0.0)
    assert ex.command(0.0, (1.0, 0.02, 0.0)).omega < 0.0   # left of the line: steer right
    assert ex.command(0.0, (1.0, -0.02, 0.0)).omega > 0.0
    # the correction is bounded: far off the line the desired heading error is 5 deg
    w = ex.command(0.0, (1.0, 1.0, 0.0)).omega
    assert w == pytest.approx(2.0 * -math.radians(5.0))
    assert abs(ex.command(0.0, (1.0, 0.0, 1.0)).omega) == pytest.approx(0.5)  # clamped
    for bad in (None, (1.0, math.nan, 0.0), ("a", 0, 0)):
        assert ex.command(0.0, bad) == Twist(0.0, 0.0)
    assert ex.command(ExitParams().duration, (0.0, 0.0, 0.0)) == Twist(0.0, 0.0)


def drive(mode, d0=0.0, psi0_deg=1.0, odom_frame=(0.4, -2.0, 0.7), exit_at=4.5, weight=1.0,
          mount=MOUNT):
    """Follow the row Y = 0 with a fixed twist (heading error psi0 kept: a controller that left
    an error), the end of row at x = ``exit_at``, then the exit on odometry (a rotated and
    shifted odometry frame), seen by a camera at ``mount``. ``weight`` None: the default
    ``line_heading_weight``. Returns (machine, true final pose)."""
    ep = (ExitParams(mode=mode) if weight is None
          else ExitParams(mode=mode, line_heading_weight=weight))
    p = StateMachineParams(rate_hz=20.0, exit_confirm_frames=1, exit=ep)
    sm = RowStateMachine(p, controller=lambda det: Twist(0.5, 0.0), mounting=mount, camera=CAM)
    ox, oy, oyaw = odom_frame
    c, s = math.cos(oyaw), math.sin(oyaw)

    def odom(pose):
        x, y, yaw = pose
        return ox + c * x - s * y, oy + s * x + c * y, yaw + oyaw

    pose, t, dt = (0.0, d0, math.radians(psi0_deg)), 0.0, 0.05
    while sm.state != RowState.HALTED and t < 40.0:
        sm.on_odom(*odom(pose)[:2], t, yaw=odom(pose)[2])
        if sm.state == RowState.EXITING:
            sm.on_row(RowDetection.invalid(shifts=3), t)  # the headland: no row
        elif pose[0] < exit_at:
            sm.on_row(seen(pose, mount=mount), t)
        else:
            det = seen(pose, mount=mount, shifts=2)
            det.eor_detected, det.eor_filtered = True, 250.0
            sm.on_row(det, t)
        cmd = sm.command(t)
        pose = arc_step(pose, cmd.v, cmd.omega, dt)
        t += dt
    return sm, pose


def test_line_exit_corrects_what_the_hold_exit_carries():
    sm, (x, y, yaw) = drive("line")
    assert sm.state == RowState.HALTED and x > 7.0
    assert "tracking the row line" in next(tr.reason for tr in sm.transitions
                                       if tr.target == RowState.EXITING)
    assert abs(y) < 0.01 and abs(math.degrees(yaw)) < 0.5
    # the fitted line is the row (odometry frame: the row Y = 0 rotated by 0.7 rad)
    assert sm.exit_line.heading == pytest.approx(0.7, abs=math.radians(0.05))
    hold, (_, yh, yawh) = drive("hold")
    assert hold.state == RowState.HALTED
    assert abs(yh) > 0.08 and math.degrees(yawh) == pytest.approx(1.0, abs=0.1)
    # the default line heading is half the fit's, half the hold's (the robot's yaw, 1 deg off
    # here): through the fitted line's point level with the robot, so the offset is corrected
    # and half the heading error is left
    half, (_, y2, yaw2) = drive("line", weight=0.5)
    assert half.exit_line.heading == pytest.approx(0.7 + math.radians(0.5), abs=math.radians(0.05))
    assert math.degrees(yaw2) == pytest.approx(0.5, abs=0.1) and abs(y2) < abs(yh) / 2


def follow_to_end(sm, row_y_at, x_end: float, dx: float = 0.025, dt: float = 0.05) -> float:
    """Drive ``sm`` straight along y = 0 (odometry exact, yaw 0) seeing the ground line
    Y = ``row_y_at(x)`` up to ``x_end``, then one end-of-row frame of that row (the end in the
    exit band); returns the time of that frame."""
    t, x = 0.0, 0.0
    while x < x_end:
        sm.on_odom(x, 0.0, t, yaw=0.0)
        sm.on_row(seen((x, 0.0, 0.0), row_y_at(x)), t)
        sm.command(t)
        x += dx
        t += dt
    det = seen((x, 0.0, 0.0), row_y_at(x), shifts=2)
    det.eor_detected, det.eor_filtered = True, 250.0
    sm.on_odom(x, 0.0, t, yaw=0.0)
    sm.on_row(det, t)
    return t


def test_doubtful_line_falls_back_to_the_hold():
    # the detections see a row 0.3 m to the left while the robot drives at 0: a line that far
    # from the robot is not the row it followed (or the geometry is wrong): hold the heading
    p = StateMachineParams(rate_hz=20.0, exit_confirm_frames=1)
    sm = RowStateMachine(p, controller=lambda det: Twist(0.5, 0.0))
    t = follow_to_end(sm, lambda x: 0.3, 3.0)
    assert sm.state == RowState.EXITING and sm.exit_line is None
    assert "row line doubtful: robot -30.0 cm" in sm.reason
    assert sm.command(t) == Twist(0.5, 0.0)  # holding yaw 0


@pytest.mark.parametrize("mount", [MOUNT, CameraMounting(height=1.4, tilt=math.radians(25.0),
                                                         forward=0.3),
                                   CameraMounting(height=1.2, tilt=math.radians(30.0),
                                                  forward=0.2)])
@pytest.mark.parametrize("psi0_deg", [-1.5, 1.0])
def test_default_line_exit_takes_the_rows_direction_not_the_robots(mount, psi0_deg):
    # the robot still turning onto its row when the exit starts (a camera that sees the row's
    # end from far starts the exit early, before the robot has converged): its yaw is psi0 off
    # the row. The default exit line is the rows' fitted direction alone (line_heading_weight
    # 1), so the robot's heading error is not carried through the exit; with half the robot's
    # yaw in it (the weight 0.5 of before) half of psi0 was (about 4 cm over a 4.5 m exit)
    sm, (_, y, yaw) = drive("line", psi0_deg=psi0_deg, weight=None, mount=mount)
    assert sm.state == RowState.HALTED
    assert sm.exit_line.heading == pytest.approx(0.7, abs=math.radians(0.05))
    assert abs(math.degrees(yaw)) < 0.2 and abs(y) < 0.01
