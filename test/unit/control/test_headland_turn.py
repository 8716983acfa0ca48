"""Headland turn: planning (types, footprint in the headland, clear of the rows) and tracking
closed-loop on odometry."""

import math

import numpy as np
import pytest

from croprow_ros1.control.geometry import c_R_e
from croprow_ros1.control.headland_turn import (
    Arc,
    LineHold,
    Pivot,
    TurnTracker,
    body_corners,
    plan_turn,
    wheel_corners,
    wrap,
)
from croprow_ros1.control.params import TurnParams
from croprow_ros1.params import ParamError
from croprow_ros1.perception.detection import RowDetection


def _drive(plan, p, pose, odom_scale=0.0, steps=4000, dt=0.02, push=None):
    """Unicycle with a first-order lag following the tracker; the odometry (what the tracker
    sees) over-reports the yaw rate by ``odom_scale``. Returns (true poses, odometry poses)."""
    tr = TurnTracker(plan, p)
    true, odom = list(pose), list(pose)
    v = w = 0.0
    traj, otraj = [tuple(true)], [tuple(odom)]
    for k in range(steps):
        if push is not None and k == push[0]:
            true[1] += push[1]
            odom[1] += push[1]
        cmd = tr.command(*odom)
        if tr.done:
            break
        v += (cmd.v - v) * min(1.0, dt / 0.1)
        w += (cmd.omega - w) * min(1.0, dt / 0.1)
        for st, ws in ((true, w), (odom, w * (1 + odom_scale))):
            st[0] += v * dt * math.cos(st[2])
            st[1] += v * dt * math.sin(st[2])
            st[2] = wrap(st[2] + ws * dt)
        traj.append(tuple(true))
        otraj.append(tuple(odom))
    assert tr.done, "the turn never finished"
    return traj, otraj


@pytest.mark.parametrize("step,spacing", [(1, 0.5), (-1, 0.5), (1, 0.75), (2, 0.5), (-2, 0.75)])
def test_u_turn_is_a_semicircle_of_half_the_row_step(step, spacing):
    p = TurnParams(row_spacing=spacing)
    plan = plan_turn((0.0, 0.0, 0.0), step, -1.5, p)
    assert plan.ok and plan.kind == "u", plan.reason
    assert plan.radius == pytest.approx(abs(step) * spacing / 2)
    arcs = [s for s in plan.segments if isinstance(s, Arc)]
    assert len(arcs) == 2 and sum(a.sweep for a in arcs) == pytest.approx(math.copysign(math.pi, step))
    end = arcs[-1].pose(1.0)
    assert end[0] == pytest.approx(plan.turn_x, abs=1e-9)
    assert end[1] == pytest.approx(step * spacing, abs=1e-9)
    assert abs(wrap(end[2] - math.pi)) < 1e-9           # facing back into the rows
    # the robot stays in the headland and the wheels off the row direction clear the row ends
    poses = plan.poses()
    assert max(body_corners(q, p)[:, 0].max() for q in poses) <= plan.headland_x - p.margin + 1e-6
    assert plan.min_wheel_x >= plan.row_end_x + p.margin - 1e-6


def test_custom_radius_adds_a_straight_across():
    p = TurnParams(row_spacing=0.5, turn_radius=0.4)
    plan = plan_turn((0.0, 0.0, 0.0), 2, -1.5, p)   # 1 m across, radius 0.4
    assert plan.ok and plan.kind == "u"
    assert [type(s).__name__ for s in plan.segments] == ["Arc", "Line", "Arc"]
    assert plan.segments[1].length == pytest.approx(0.2)


def test_narrow_headland_or_small_step_gives_a_pivot_turn():
    # radius 0.25 m below min_radius 0.3: pivot turn
    plan = plan_turn((0.0, 0.0, 0.0), 1, -1.5, TurnParams(min_radius=0.3))
    assert plan.ok and plan.kind == "pivot"
    assert [type(s).__name__ for s in plan.segments] == ["Pivot", "Line", "Pivot"]
    # a headland that holds a pivot (1.33 m) but no U turn (1.40 m), row ends known exactly
    p = TurnParams(headland_depth=1.36, row_end_uncertainty=0.0)
    plan = plan_turn((0.0, 0.0, 0.0), 1, -0.6, p)
    assert plan.ok and plan.kind == "pivot", plan.reason
    poses = plan.poses()
    assert max(body_corners(q, p)[:, 0].max() for q in poses) <= plan.headland_x - p.margin + 1e-6
    # the robot stood 0.6 m past the row ends: it drives on to the turn point first
    assert plan.turn_x > 0 and plan.segments[0].length == pytest.approx(plan.turn_x)


def test_row_end_uncertainty_takes_the_worst_case_of_each_check():
    # the exit started somewhere within row_end_ahead +- u of the row's end (the perception
    # decides): the headland edge may be u nearer, and so may the row ends behind the robot
    exact = TurnParams(headland_depth=3.0, row_end_uncertainty=0.0)
    unsure = TurnParams(headland_depth=3.0, row_end_uncertainty=0.4)
    a = plan_turn((0.0, 0.0, 0.0), 1, -2.0, exact)
    b = plan_turn((0.0, 0.0, 0.0), 1, -2.0, unsure)
    assert a.ok and b.ok and a.kind == b.kind == "u"
    assert b.headland_x == pytest.approx(-2.0 - 0.4 + 3.0)
    assert b.row_end_x == pytest.approx(-2.0 + 0.4)
    # 2.0 m past the nominal ends the U turn fits the exact headland where it stands, but not
    # one 0.4 m shallower: it backs up until it fits that one too
    assert a.turn_x == 0.0 and a.max_x <= a.headland_x - exact.margin
    assert b.turn_x < 0.0 and b.segments[0].reverse
    assert b.max_x == pytest.approx(b.headland_x - unsure.margin)
    assert b.max_x <= -2.0 - 0.4 + 3.0 - unsure.margin + 1e-9
    # right at the row ends the wheels need the margin from ends up to 0.4 m nearer: it drives on
    c = plan_turn((0.0, 0.0, 0.0), 1, 0.0, unsure)
    assert c.ok and c.turn_x > 0.0
    assert c.min_wheel_x >= 0.4 + unsure.margin - 1e-9


def test_robot_too_far_out_reverses_to_the_turn_point():
    # 2.5 m past the row ends in a 3 m headland: the turn would leave it, so it backs up
    p = TurnParams(headland_depth=3.0)
    plan = plan_turn((0.0, 0.0, 0.0), 1, -2.5, p)
    assert plan.ok and plan.turn_x < 0 and plan.segments[0].reverse
    assert plan.max_x <= plan.headland_x - p.margin + 1e-6


def test_headland_too_shallow_refuses_with_a_reason():
    plan = plan_turn((0.0, 0.0, 0.0), 1, -0.5, TurnParams(headland_depth=1.0,
                                                          row_end_uncertainty=0.0))
    assert not plan.ok and not plan.segments
    assert "headland" in plan.reason and "1.00 m given" in plan.reason
    assert "pivot turn needs a 1.33 m headland" in plan.reason
    # the row ends' uncertainty counts twice (nearer for the headland, nearer for the wheels)
    plan = plan_turn((0.0, 0.0, 0.0), 1, -0.5, TurnParams(headland_depth=1.0,
                                                          row_end_uncertainty=0.3))
    assert "pivot turn needs a 1.93 m headland" in plan.reason
    plan = plan_turn((0.0, 0.0, 0.0), 1, -1.5, TurnParams(turn_type="u", min_radius=0.4))
    assert not plan.ok and "min_radius" in plan.reason
    plan = plan_turn((math.nan, 0.0, 0.0), 1, -1.5, TurnParams())
    assert not plan.ok and "odometry" in plan.reason


def test_params_reject_nonsense():
    with pytest.raises(ParamError, match="row_step"):
        TurnParams(row_step=0)
    with pytest.raises(ParamError, match="turn_type"):
        TurnParams(turn_type="k")
    assert [TurnParams(row_step=1).step(i) for i in range(4)] == [1, -1, 1, -1]
    assert [TurnParams(row_step=-2, alternate=False).step(i) for i in range(3)] == [-2, -2, -2]


@pytest.mark.parametrize("kind", ["u", "pivot"])
@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (3.0, -2.0, 2.5)])
def test_tracker_ends_on_the_target_row_line(kind, origin):
    p = TurnParams(turn_type=kind)
    plan = plan_turn(origin, 1, -1.5, p)
    assert plan.ok
    # start 4 cm off the row line and turned 2 deg (the exit's end), in odometry
    x, y, h = plan.to_odom(0.0, 0.04, math.radians(2.0))
    traj, _ = _drive(plan, p, (x, y, h))
    ex, ey, eh = plan.to_row_frame(*traj[-1])
    assert ey == pytest.approx(plan.target_y, abs=0.03)
    assert abs(wrap(eh - math.pi)) < math.radians(3.0)
    assert ex == pytest.approx(plan.turn_x, abs=0.1)
    # the true path kept the robot in the headland (plus the tracking error)
    assert max(body_corners(plan.to_row_frame(*q), p)[:, 0].max() for q in traj) <= \
        plan.headland_x - p.margin + 0.05


def test_tracker_is_closed_loop_on_odometry():
    p = TurnParams()
    plan = plan_turn((0.0, 0.0, 0.0), 1, -1.5, p)
    # pushed 15 cm sideways half way round: the tracker sees it on odometry and takes most of
    # it out within the rest of the arc (open-loop timing would keep all 15 cm)
    traj, _ = _drive(plan, p, (0.0, 0.0, 0.0), push=(60, 0.15))
    _, ey, eh = traj[-1]
    assert abs(ey - plan.target_y) < 0.06 and abs(wrap(eh - math.pi)) < math.radians(15)
    # the odometry over-reports the yaw rate by 2 %: the robot ends where the odometry says
    # the row is (within the 2 deg lag of the arc's end), the true heading off by 2 % of the
    # 180 deg turned (what ACQUIRING's vision corrects)
    traj, otraj = _drive(plan, p, (0.0, 0.0, 0.0), odom_scale=0.02)
    assert abs(wrap(otraj[-1][2] - math.pi)) < math.radians(2.5)
    assert math.degrees(abs(wrap(traj[-1][2] - otraj[-1][2]))) == pytest.approx(3.6, abs=0.4)


def test_tracker_gives_zero_for_a_non_finite_pose_and_when_done():
    p = TurnParams()
    plan = plan_turn((0.0, 0.0, 0.0), 1, -1.5, p)
    tr = TurnTracker(plan, p)
    assert tuple(tr.command(math.nan, 0.0, 0.0)) == (0.0, 0.0)
    cmd = tr.command(0.0, 0.0, 0.0)
    assert cmd.v > 0 and cmd.omega > 0           # left turn
    tr.index = len(plan.segments)
    assert tr.done and tuple(tr.command(0.0, 0.0, 0.0)) == (0.0, 0.0)
    bad = plan_turn((0.0, 0.0, 0.0), 1, -0.5, TurnParams(headland_depth=1.0))
    assert TurnTracker(bad, p).done


def test_pivot_turns_on_the_spot():
    p = TurnParams(turn_type="pivot")
    plan = plan_turn((0.0, 0.0, 0.0), -1, -1.5, p)
    assert isinstance(plan.segments[0], Pivot)
    cmd = TurnTracker(plan, p).command(*plan.to_odom(plan.turn_x, 0.0, 0.0))
    assert cmd.v == 0.0 and cmd.omega < 0        # right turn, on the spot


def test_line_hold_steers_back_onto_the_line():
    p = TurnParams()
    plan = plan_turn((0.0, 0.0, 0.0), 1, -1.5, p)
    hold = LineHold(plan, (0.0, 0.5), math.pi, p, 0.25)
    # heading pi, 5 cm to the right of travel (travel -x: right is +y)
    _, e, _ = hold.offset(0.0, 0.55, math.pi)
    assert e == pytest.approx(-0.05)
    assert hold.command(0.0, 0.55, math.pi).omega > 0   # turn left, back to the line
    assert hold.command(0.0, 0.5, math.pi).omega == pytest.approx(0.0, abs=1e-9)


def test_footprint_shapes():
    p = TurnParams()
    c = body_corners((0.0, 0.0, 0.0), p)
    assert np.allclose(sorted(c[:, 0]), [-0.495, -0.495, 0.495, 0.495])
    w = wheel_corners((0.0, 0.0, math.pi / 2), p)
    centres = w.mean(axis=1)
    assert np.allclose(sorted(np.round(centres[:, 0], 4)), [-0.2775, -0.2775, 0.2775, 0.2775])


def image_row(lateral, heading, mount, cam, v_top=0.0, v_bottom=511.0):
    """The scan-space detection of the ground line through (0, lateral) at ``heading`` to the
    robot's x axis (base_link), projected by the pinhole model, from image row v_top to
    v_bottom (also test_headland_turn_rules.py's)."""
    R = c_R_e(mount.tilt)
    uv = []
    for s in (1.5, 3.0):
        p = np.array([s * math.cos(heading), lateral + s * math.sin(heading), 0.0])
        c = R @ (p - np.array([mount.forward, 0.0, mount.height]))
        uv.append((cam.fx * c[0] / c[2] + cam.cx, cam.fy * c[1] / c[2] + cam.cy))
    (u0, v0), (u1, v1) = uv

    def at(v):
        return u0 + (u1 - u0) * (v - v0) / (v1 - v0)

    return RowDetection.from_points(at(v_top), v_top, at(v_bottom), v_bottom, confidence=0.9)


@pytest.mark.parametrize("lateral, heading_deg", [(0.0, 0.0), (0.04, 0.0), (-0.03, 2.5),
                                                  (0.06, -2.2), (-0.2, 10.0)])
def test_row_in_base_link_inverts_the_camera_projection(lateral, heading_deg):
    from croprow_ros1.control.headland_turn import row_in_base_link
    from croprow_ros1.control.params import CameraIntrinsics, CameraMounting

    for mount in (CameraMounting(), CameraMounting(height=0.7, tilt=math.radians(25), forward=0.2)):
        cam = CameraIntrinsics()
        det = image_row(lateral, math.radians(heading_deg), mount, cam)
        lat, head = row_in_base_link(det, cam, mount)
        assert lat == pytest.approx(lateral, abs=1e-3)
        assert math.degrees(head) == pytest.approx(heading_deg, abs=0.02)


def test_row_in_base_link_rejects_what_is_not_on_the_ground():
    from croprow_ros1.control.headland_turn import row_in_base_link
    from croprow_ros1.control.params import CameraIntrinsics, CameraMounting
    from croprow_ros1.perception.detection import RowDetection

    cam, mount = CameraIntrinsics(), CameraMounting(tilt=math.radians(5))  # horizon in view
    above = RowDetection.from_points(250.0, 0.0, 260.0, 100.0)  # the whole line above it
    assert row_in_base_link(above, cam, mount) is None
    assert row_in_base_link(RowDetection.invalid(), CameraIntrinsics(), CameraMounting()) is None
    assert row_in_base_link(None, cam, mount) is None
