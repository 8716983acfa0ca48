"""control/headland_turn.py's parts, each against its own definition: the segments' samples
(ends, spacing, heading; reversed lines, pivots either way), the row frame <-> odometry
transforms at a rotated origin, the plan's sampled poses, the pivot turn's exact segments to
either side, the line hold's offsets and the row seen on the ground from a short or partly
hidden image line."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_headland_turn import image_row

from croprow_ros1.control.headland_turn import (
    Arc,
    Line,
    LineHold,
    Pivot,
    TurnPlan,
    TurnTracker,
    body_corners,
    plan_turn,
    row_in_base_link,
    wheel_corners,
    wrap,
)
from croprow_ros1.control.params import CameraIntrinsics, CameraMounting, RobotLimits, TurnParams
from croprow_ros1.perception.detection import RowDetection

ORIGIN = (3.0, -2.0, 0.7)   # a row frame off the odometry origin, rotated


@pytest.mark.parametrize('reverse', [False, True])
def test_a_lines_samples_run_evenly_from_a_to_b(reverse):
    seg = Line((1.0, -2.0), (4.0, 2.0), reverse=reverse)
    assert seg.length == pytest.approx(5.0)
    h = math.atan2(4.0, 3.0) + (math.pi if reverse else 0.0)
    for n in (2, 3, 6):
        pts = np.array(seg.sample(n))
        t = np.linspace(0.0, 1.0, n)
        assert np.allclose(pts[:, 0], 1.0 + 3.0 * t) and np.allclose(pts[:, 1], -2.0 + 4.0 * t)
        assert np.allclose(pts[:, 2], wrap(h))
    assert len(seg.sample(0)) == 2 and len(seg.sample(1)) == 2   # at least its two ends
    assert seg.sample(1)[0][:2] == (1.0, -2.0) and seg.sample(1)[1][:2] == (4.0, 2.0)


@pytest.mark.parametrize('sweep', [math.pi / 2, -math.pi / 2, 2.5])
def test_a_pivots_samples_turn_evenly_on_the_spot(sweep):
    seg = Pivot((2.0, -0.5), 0.3, sweep)
    assert seg.length == 0.0 and seg.heading == pytest.approx(wrap(0.3 + sweep))
    for n in (2, 5, 9):
        pts = seg.sample(n)
        assert len(pts) == n
        assert all(p[:2] == (2.0, -0.5) for p in pts)
        want = [wrap(0.3 + t * sweep) for t in np.linspace(0.0, 1.0, n)]
        assert np.allclose([p[2] for p in pts], want)
    assert len(seg.sample(1)) == 2
    assert seg.sample(1)[-1][2] == pytest.approx(wrap(0.3 + sweep))


def test_an_arcs_samples_lie_on_its_circle_tangent_to_travel():
    seg = Arc((1.0, 2.0), 0.8, -math.pi / 2, math.pi / 2)   # left quarter from (1, 1.2)
    pts = seg.sample(7)
    assert pts[0] == pytest.approx((1.0, 1.2, 0.0)) and pts[-1] == pytest.approx((1.8, 2.0,
                                                                                 math.pi / 2))
    for x, y, h in pts:
        assert math.hypot(x - 1.0, y - 2.0) == pytest.approx(0.8)
        # left turn: the heading is the radius direction + 90 deg
        assert wrap(h - math.atan2(y - 2.0, x - 1.0)) == pytest.approx(math.pi / 2)


def test_the_row_frame_and_odometry_transforms_are_inverse_rigid_motions():
    plan = plan_turn(ORIGIN, 1, -1.5, TurnParams())
    ox, oy, oh = ORIGIN
    assert plan.to_odom(0.0, 0.0, 0.0) == pytest.approx(ORIGIN)
    assert plan.to_odom(2.0, 0.0, 0.0) == pytest.approx(
        (ox + 2 * math.cos(oh), oy + 2 * math.sin(oh), oh))
    assert plan.to_odom(0.0, 1.0, math.pi) == pytest.approx(
        (ox - math.sin(oh), oy + math.cos(oh), wrap(math.pi + oh)))   # y: the row frame's left
    for pose in ((1.5, -0.7, 2.0), (-3.0, 4.0, -2.9), (0.2, 0.3, 0.0)):
        back = plan.to_row_frame(*plan.to_odom(*pose))
        assert back == pytest.approx(pose)
        odom = plan.to_odom(*pose)
        assert math.hypot(odom[0] - ox, odom[1] - oy) == pytest.approx(math.hypot(*pose[:2]))


@pytest.mark.parametrize('turn_type', ['u', 'pivot'])
def test_the_plans_poses_sample_every_segment_from_the_start_to_the_target(turn_type):
    p = TurnParams(turn_type=turn_type, headland_depth=3.0)
    plan = plan_turn((0.0, 0.0, 0.0), 1, 0.5, p)
    assert plan.ok, plan.reason
    poses = plan.poses()
    counts = [24 if isinstance(s, Pivot) else int(s.length * 40) + 2 for s in plan.segments]
    assert len(poses) == sum(counts)
    fine = plan.poses(per_metre=100)
    assert len(fine) == sum(24 if isinstance(s, Pivot) else int(s.length * 100) + 2
                            for s in plan.segments)
    assert poses[0] == pytest.approx((0.0, 0.0, 0.0))
    assert poses[-1] == pytest.approx((plan.turn_x, plan.target_y, math.pi))
    # consecutive samples of a driven segment are at most 1 / per_metre apart
    start = 0
    for seg, n in zip(plan.segments, counts):
        chunk = np.array(poses[start:start + n])
        start += n
        if not isinstance(seg, Pivot):
            steps = np.hypot(*np.diff(chunk[:, :2], axis=0).T)
            assert steps.max() <= 1.0 / 40 + 1e-9


@pytest.mark.parametrize('step', [1, -1, 2])
def test_the_pivot_turn_is_pivot_line_pivot_to_the_target_row(step):
    p = TurnParams(turn_type='pivot', row_spacing=0.5, headland_depth=3.0)
    plan = plan_turn((0.0, 0.0, 0.0), step, 0.5, p)
    assert plan.ok and plan.kind == 'pivot' and plan.radius == 0.0
    segs = plan.segments
    if isinstance(segs[0], Line) and not isinstance(segs[1], Line):
        segs = segs[1:]                     # the lead along the row to the turn point
    first, across, last = segs
    x1, side, y_t = plan.turn_x, math.copysign(1.0, step), step * 0.5
    assert isinstance(first, Pivot) and isinstance(across, Line) and isinstance(last, Pivot)
    assert first.at == (x1, 0.0) and first.h0 == 0.0
    assert first.sweep == pytest.approx(side * math.pi / 2)
    assert across.a == (x1, 0.0) and across.b == (x1, y_t) and not across.reverse
    assert last.at == (x1, y_t)
    assert last.h0 == pytest.approx(side * math.pi / 2)
    assert last.sweep == pytest.approx(side * math.pi / 2)
    assert abs(wrap(last.heading - math.pi)) < 1e-12   # driven back along the target row
    assert plan.reason == (f"pivot turn {'left' if step > 0 else 'right'} by {abs(step)} "
                           f"row{'s' if abs(step) > 1 else ''}, turn point {x1:+.2f} m")


def test_the_line_holds_offsets_in_a_rotated_row_frame():
    p = TurnParams()
    plan = plan_turn(ORIGIN, 1, -1.5, p)
    hold = LineHold(plan, (1.0, 0.5), math.pi, p, 0.25)
    # row frame (-1.0, 0.62): 2 m along the line (heading pi), 12 cm right of travel
    along, e, herr = hold.offset(*plan.to_odom(-1.0, 0.62, math.pi - 0.1))
    assert along == pytest.approx(2.0) and e == pytest.approx(-0.12)
    assert herr == pytest.approx(-0.1)
    hold2 = LineHold(plan, (0.5, -0.3), math.pi / 2, p, 0.25)   # along +y
    along, e, herr = hold2.offset(*plan.to_odom(0.2, 1.2, math.pi / 2 + 0.05))
    assert (along, e, herr) == pytest.approx((1.5, 0.3, 0.05))


def test_a_short_image_line_still_gives_the_row():
    cam, mount = CameraIntrinsics(), CameraMounting()
    det = image_row(0.05, math.radians(4.0), mount, cam, 470.0, 511.0)   # < 1 m of ground
    lat, head = row_in_base_link(det, cam, mount)
    assert lat == pytest.approx(0.05, abs=1e-6) and head == pytest.approx(math.radians(4.0))


def test_two_ground_points_within_range_make_a_row_one_does_not():
    from croprow_ros1.control.ground import pixel_to_ground

    cam, mount = CameraIntrinsics(), CameraMounting(tilt=math.radians(8.0))
    line = image_row(0.1, 0.0, mount, cam)

    def u_at(v):
        return line.anchor_x + (line.bottom_x - line.anchor_x) * v / 511.0

    def dist(v):
        p = pixel_to_ground(u_at(v), v, mount, cam)
        return math.inf if p is None else math.hypot(*p)

    lo, hi = 0.0, 511.0      # the row v* where the line's ground point is 15 m away
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if dist(mid) > 15.0 else (lo, mid)
    d = 3.0                  # 16 samples 3 px apart, the last `below` of them within 15 m

    def det(below):
        bottom = hi + (below - 0.5) * d
        top = bottom - 15 * d
        return RowDetection.from_points(u_at(top), top, u_at(bottom), bottom, confidence=0.9)

    assert row_in_base_link(det(1), cam, mount) is None
    got = row_in_base_link(det(2), cam, mount)
    assert got is not None
    assert got[0] == pytest.approx(0.1, abs=1e-6) and got[1] == pytest.approx(0.0, abs=1e-9)
    # the range is a parameter: 16 m brings more of the line in
    assert row_in_base_link(det(1), cam, mount, max_range=16.0) is not None


# ---- the plan's U turn, its reasons ---------------------------------------------------------

@pytest.mark.parametrize('step', [2, -2])
def test_the_u_turn_is_arc_line_arc_with_the_documented_geometry(step):
    p = TurnParams(turn_type='u', row_spacing=0.5, turn_radius=0.3, headland_depth=4.0,
                   min_radius=0.2)
    plan = plan_turn((0.0, 0.0, 0.0), step, 0.5, p)
    assert plan.ok and plan.kind == 'u' and plan.radius == 0.3
    segs = [s for s in plan.segments if not (isinstance(s, Line) and s.a == (0.0, 0.0))]
    first, across, last = segs
    x1, side, Y, r = plan.turn_x, math.copysign(1.0, step), 1.0, 0.3
    assert first.centre == (x1, side * r) and first.radius == r
    assert first.phi0 == pytest.approx(-side * math.pi / 2)
    assert first.sweep == pytest.approx(side * math.pi / 2)
    assert first.pose(0.0)[:2] == pytest.approx((x1, 0.0))      # leaves the row line
    assert across.a == pytest.approx((x1 + r, side * r))
    assert across.b == pytest.approx((x1 + r, side * (Y - r)))   # |Y| - 2 r across
    assert last.centre == pytest.approx((x1, side * (Y - r))) and last.phi0 == 0.0
    assert last.sweep == pytest.approx(side * math.pi / 2)
    end = last.pose(1.0)
    assert end[:2] == pytest.approx((x1, side * Y)) and abs(wrap(end[2] - math.pi)) < 1e-12
    assert plan.reason == (f"u turn {'left' if step > 0 else 'right'} by 2 rows, "
                           f"radius 0.30 m, turn point {x1:+.2f} m")


def test_the_plans_reasons_name_what_refused_it():
    p = TurnParams(turn_type='u', row_spacing=0.5, turn_radius=0.6)
    plan = plan_turn((0.0, 0.0, 0.0), 1, 0.5, p)
    assert not plan.ok and plan.reason == 'U-turn radius 0.60 m > half the row step (0.25 m)'
    plan = plan_turn((0.0, 0.0, 0.0), 1, 0.5, TurnParams(turn_type='u', min_radius=0.3))
    assert not plan.ok and plan.reason == 'U-turn radius 0.25 m < min_radius 0.30 m'
    plan = plan_turn((0.0, 0.0, 0.0), 1, 0.5, TurnParams(turn_type='u', min_radius=0.25))
    assert plan.ok and plan.kind == 'u'          # the radius may equal min_radius
    assert plan.reason == f"u turn left by 1 row, radius 0.25 m, turn point {plan.turn_x:+.2f} m"
    plan = plan_turn((0.0, math.nan, 0.0), 1, 0.5, TurnParams())
    assert not plan.ok and plan.reason == 'no usable odometry pose for the turn'
    assert not plan_turn((0.0, 0.0, 0.0), 1, math.inf, TurnParams()).ok
    # auto: both kinds tried, both reasons given
    plan = plan_turn((0.0, 0.0, 0.0), 1, 0.5, TurnParams(headland_depth=0.5))
    assert not plan.ok
    parts = plan.reason.split('; ')
    assert len(parts) == 2 and parts[0].startswith('u turn needs a ') and \
        parts[1].startswith('pivot turn needs a ') and parts[1].endswith('0.50 m given')


# ---- footprint ------------------------------------------------------------------------------

def test_body_and_wheel_corners_at_a_turned_pose():
    p = TurnParams()
    hl, hw = p.body_length / 2, p.body_width / 2
    pose = (1.0, -2.0, math.radians(30.0))
    c, s = math.cos(pose[2]), math.sin(pose[2])

    def place(lx, ly):
        return (1.0 + c * lx - s * ly, -2.0 + s * lx + c * ly)

    want = [place(hl, hw), place(hl, -hw), place(-hl, -hw), place(-hl, hw)]
    assert np.allclose(body_corners(pose, p), want)
    wheels = wheel_corners(pose, p)
    assert wheels.shape == (4, 4, 2)
    dx, dy = p.wheel_diameter / 2, p.wheel_width / 2
    k = 0
    for sx in (1, -1):
        for sy in (1, -1):
            cx, cy = sx * p.wheel_base / 2, sy * p.track_width / 2
            want = [place(cx + dx, cy + dy), place(cx + dx, cy - dy), place(cx - dx, cy - dy),
                    place(cx - dx, cy + dy)]
            assert np.allclose(wheels[k], want), (sx, sy)
            k += 1


# ---- tracking ---------------------------------------------------------------------------------

def _plan_of(segments):
    return TurnPlan(origin=(0.0, 0.0, 0.0), step=1, target_y=0.5, row_end_x=0.0, headland_x=3.0,
                    segments=list(segments), ok=True)


def test_the_line_law_steers_by_the_documented_formula():
    p = TurnParams(speed=0.3, heading_gain=2.5, lateral_gain=2.0)
    seg = Line((1.0, 0.5), (1.0, 2.5))               # heading +y: left of travel is -x
    tr = TurnTracker(_plan_of([seg]), p)
    cmd = tr.command(1.0, 1.0, math.pi / 2)
    assert cmd.v == pytest.approx(0.3) and cmd.omega == pytest.approx(0.0, abs=1e-12)
    tr.command(1.0, 2.3, math.pi / 2)                 # 1.8 m along its 2 m: not yet done
    assert tr.index == 0
    for dx, dh in ((0.05, 0.0), (-0.1, 0.2), (0.02, -0.3)):
        e = -dx                                        # + x is right of travel
        cmd = tr.command(1.0 + dx, 1.2, math.pi / 2 + dh)
        desired = math.pi / 2 - math.atan(2.0 * e)
        assert tr.cross_track == pytest.approx(e)
        assert cmd.omega == pytest.approx(2.5 * wrap(desired - (math.pi / 2 + dh)))
        assert cmd.v == pytest.approx(0.3)
    assert tr.index == 0
    tr.command(1.0, 2.5, math.pi / 2)                 # at its end: the line is done
    assert tr.done


def test_a_reversed_line_backs_up_and_steers_the_other_way():
    p = TurnParams(speed=0.3, heading_gain=2.5, lateral_gain=2.0)
    seg = Line((0.0, 0.0), (-1.0, 0.0), reverse=True)  # backing along -x, heading 0
    tr = TurnTracker(_plan_of([seg]), p)
    cmd = tr.command(-0.3, 0.0, 0.0)
    assert cmd.v == pytest.approx(-0.3) and cmd.omega == pytest.approx(0.0, abs=1e-12)
    cmd = tr.command(-0.3, 0.04, 0.0)                 # 4 cm to +y: right of travel (-x)
    e = -0.04
    desired = wrap(seg.heading + math.atan(2.0 * e))
    assert cmd.v == pytest.approx(-0.3)
    assert cmd.omega == pytest.approx(2.5 * wrap(desired - 0.0))


def test_a_tight_arc_slows_to_its_yaw_rate_limit():
    p = TurnParams(speed=0.3)
    arc = Arc((0.0, 0.15), 0.15, -math.pi / 2, math.pi / 2)   # left, radius 0.15 m
    tr = TurnTracker(_plan_of([arc]), p, RobotLimits(max_omega=1.0))
    cmd = tr.command(0.0, 0.0, 0.0)
    assert cmd.v == pytest.approx(0.8 * 1.0 * 0.15)            # 0.12 m/s < speed
    assert cmd.omega == pytest.approx(0.12 / 0.15 * 1.0, rel=1e-9)  # v kappa on the arc
    wide = Arc((0.0, 2.0), 2.0, -math.pi / 2, math.pi / 2)
    cmd = TurnTracker(_plan_of([wide]), p, RobotLimits(max_omega=1.0)).command(0.0, 0.0, 0.0)
    assert cmd.v == pytest.approx(0.3) and cmd.omega == pytest.approx(0.3 / 2.0)


def test_a_pivot_slows_within_ten_degrees_of_its_heading_but_not_below_a_floor():
    p = TurnParams(pivot_omega=0.8)
    tr = TurnTracker(_plan_of([Pivot((0.0, 0.0), 0.0, math.pi / 2)]), p)
    for err_deg, w in ((40.0, 0.8), (10.5, 0.8), (5.0, 0.4), (2.0, 0.25), (9.0, 0.72)):
        cmd = tr.command(0.0, 0.0, math.pi / 2 - math.radians(err_deg))
        assert cmd.v == 0.0 and cmd.omega == pytest.approx(w), err_deg
    cmd = tr.command(0.0, 0.0, math.pi / 2 + math.radians(5.0))   # overshot: back, slowly
    assert cmd.omega == pytest.approx(-0.4)
    assert tr.command(0.0, 0.0, math.pi / 2 - math.radians(0.5)) == TurnTracker(
        _plan_of([]), p).command(0.0, 0.0, 0.0)                    # within 1 deg: done
    assert tr.done
    fast = TurnTracker(_plan_of([Pivot((0.0, 0.0), 0.0, math.pi / 2)]),
                       TurnParams(pivot_omega=2.0), RobotLimits(max_omega=1.5))
    assert fast.command(0.0, 0.0, 0.0).omega == pytest.approx(1.5)   # within the limits


def test_a_pose_at_the_plans_end_finishes_every_segment_in_one_tick():
    p = TurnParams(turn_type='u', turn_radius=0.3, headland_depth=4.0)
    plan = plan_turn((0.0, 0.0, 0.0), 2, 0.5, p)
    assert len(plan.segments) == 4 and isinstance(plan.segments[0], Line)  # lead, arc, line, arc
    tr = TurnTracker(plan, p)
    end = plan.to_odom(plan.turn_x, plan.target_y, math.pi)
    cmd = tr.command(*end)
    assert tr.done and (cmd.v, cmd.omega) == (0.0, 0.0)
