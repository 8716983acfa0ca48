"""control/exit.py by its rules, where the closed-loop exits of test_exit_line.py and
test_exit_curve.py do not reach: the bent path's geometry from any start pose and for short or
empty arcs, the ground segment of any detection (an anchor below the top edge, a row far off the
robot's axis, the horizon in the image, no measured end, an upside-down line), the line fit of
segments anywhere, in any travel direction and with degenerate ones, and the parabola's point,
heading and curvature against finite differences of its own points."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from croprow_ros1.control import ExitParams, RowState, RowStateMachine, StateMachineParams, Twist
from croprow_ros1.control.exit import RowCurve, RowLine, fit_row_curve, fit_row_line, row_segment_on_ground
from croprow_ros1.control.geometry import row_line_pixels
from croprow_ros1.control.ground import pixel_to_ground
from croprow_ros1.control.params import CameraIntrinsics, CameraMounting
from croprow_ros1.perception.detection import RowDetection

MOUNT = CameraMounting()
CAM = CameraIntrinsics.d435i_640x480()


def circle(x0, y0, h0, k, s):
    """(x, y, heading) at arc length s on the circle of curvature k from pose (x0, y0, h0)
    (computed from the centre, independently of RowLine.end)."""
    r = 1.0 / k
    cx, cy = x0 - r * math.sin(h0), y0 + r * math.cos(h0)
    h = h0 + k * s
    return cx + r * math.sin(h), cy - r * math.cos(h), h


# -- RowLine.locate: a bent path from any start pose -------------------------------------------

@pytest.mark.parametrize("start", [(2.0, -1.0, 0.7), (-3.0, 4.0, -2.4), (5.0, 5.0, math.pi)])
@pytest.mark.parametrize("k", [0.05, -0.2, 1.0])
def test_bent_path_from_any_start_pose(start, k):
    length = 1.2
    line = RowLine(*start, curvature=k, length=length)
    assert line.end == pytest.approx(circle(*start, k, length))
    for s in (0.1, 0.6, 1.1):
        x, y, h = circle(*start, k, s)
        along, e, herr, kappa = line.locate(x, y, h + 0.1)
        assert along == pytest.approx(s, abs=1e-9)
        assert e == pytest.approx(0.0, abs=1e-9)
        assert herr == pytest.approx(0.1, abs=1e-9)
        assert kappa == k
        # 3 cm to the left of the path (its normal there) is +3 cm, to the right -3 cm
        nx, ny = -math.sin(h), math.cos(h)
        assert line.offset(x + 0.03 * nx, y + 0.03 * ny, h)[1] == pytest.approx(0.03, abs=1e-9)
        assert line.offset(x - 0.03 * nx, y - 0.03 * ny, h)[1] == pytest.approx(-0.03, abs=1e-9)
    # beyond the arc's end: the straight tangent, no bend
    ex, ey, eh = circle(*start, k, length)
    along, e, herr, kappa = line.locate(ex + 0.4 * math.cos(eh), ey + 0.4 * math.sin(eh), eh)
    assert along == pytest.approx(length + 0.4, abs=1e-9) and kappa == 0.0
    assert e == pytest.approx(0.0, abs=1e-9) and herr == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("start", [(2.0, -1.0, 0.7), (-3.0, 4.0, -2.4)])
@pytest.mark.parametrize("k", [0.05, -0.2, 1.0])
def test_pose_at_walks_the_arc_then_the_tangent(start, k):
    length = 1.2
    line = RowLine(*start, curvature=k, length=length)
    for s in (-0.5, 0.0, 0.6, length):   # on the arc, also before the point
        assert line.pose_at(s) == pytest.approx(circle(*start, k, s))
    ex, ey, eh = circle(*start, k, length)
    assert line.pose_at(length + 0.7) == pytest.approx(
        (ex + 0.7 * math.cos(eh), ey + 0.7 * math.sin(eh), eh))
    # a straight line: the point plus along times its direction, behind the point too
    straight = RowLine(*start)
    for s in (-1.0, 2.5):
        assert straight.pose_at(s) == pytest.approx(
            (start[0] + s * math.cos(start[2]), start[1] + s * math.sin(start[2]), start[2]))


def test_short_arc_ends_where_its_length_says():
    # an arc of 0.5 m (shorter than 1 m): its curvature up to 0.5 m, then none
    line = RowLine(0.0, 0.0, 0.0, curvature=0.1, length=0.5)
    assert line.locate(*circle(0.0, 0.0, 0.0, 0.1, 0.3))[3] == 0.1
    ex, ey, eh = line.end
    assert line.locate(ex + 0.3 * math.cos(eh), ey + 0.3 * math.sin(eh), eh)[3] == 0.0


def test_no_arc_is_the_straight_line():
    # a length without a bend, a bend without a length: the straight line through the point,
    # behind it too (negative along)
    for line in (RowLine(1.0, 2.0, 0.3, 0.0, 3.0), RowLine(1.0, 2.0, 0.3, 0.5, 0.0),
                 RowLine(1.0, 2.0, 0.3, 0.5, -1.0)):
        assert line.end == (1.0, 2.0, 0.3)
        c, s = math.cos(0.3), math.sin(0.3)
        x, y = 1.0 - 1.0 * c - 0.2 * s, 2.0 - 1.0 * s + 0.2 * c  # 1 m behind, 0.2 m left
        assert line.locate(x, y, 0.5) == pytest.approx((-1.0, 0.2, 0.2, 0.0), abs=1e-12)


# -- row_segment_on_ground ---------------------------------------------------------------------

def seen(pose, row_y=0.0, mount=MOUNT, cam=CAM, y_top=0.0, **kw):
    ax, ay, bx, by = row_line_pixels(pose, row_y, mount, cam, y_top, cam.height - 1.0)
    return RowDetection.from_points(ax, ay, bx, by, confidence=1.0, **kw)


def on_row(seg, pose, row_y):
    _x, y, yaw = pose
    return [y + math.sin(yaw) * px + math.cos(yaw) * py - row_y for px, py in seg]


@pytest.mark.parametrize("yaw_deg", [-40.0, 25.0, 40.0])
def test_segment_length_is_on_the_ground_for_a_row_far_off_the_axis(yaw_deg):
    pose = (0.0, 0.1, math.radians(yaw_deg))
    (x0, y0), (x1, y1) = seg = row_segment_on_ground(seen(pose), MOUNT, CAM, 0.5)
    assert math.hypot(x1 - x0, y1 - y0) == pytest.approx(0.5, abs=0.005)
    assert on_row(seg, pose, 0.0) == pytest.approx([0.0, 0.0], abs=1e-6)
    # the far end lies along the row in the travel direction (the row runs at -yaw in base_link)
    assert math.atan2(y1 - y0, x1 - x0) == pytest.approx(-pose[2], abs=1e-6)


def test_segment_of_a_line_that_starts_below_the_top_edge():
    # the anchor at image row 150, not 0: the segment is still on the row, its full length when
    # the row is long enough, and ends at the anchor when it is not
    pose = (0.0, 0.05, math.radians(8.0))
    det = seen(pose, 0.12, y_top=150.0)
    seg = row_segment_on_ground(det, MOUNT, CAM, 0.5)
    assert on_row(seg, pose, 0.12) == pytest.approx([0.0, 0.0], abs=1e-6)
    (x0, y0), (x1, y1) = seg
    assert math.hypot(x1 - x0, y1 - y0) == pytest.approx(0.5, abs=0.005)
    (_, _), (fx, fy) = row_segment_on_ground(det, MOUNT, CAM, 100.0)  # up to the anchor
    assert (fx, fy) == pytest.approx(pixel_to_ground(det.anchor_x, det.anchor_y, MOUNT, CAM))


def test_segment_below_the_horizon_when_the_line_reaches_above_it():
    # a camera pitched 10 deg: the horizon lies inside the image, the line's top above it
    mount = CameraMounting(height=0.7, tilt=math.radians(10.0), forward=0.3)
    pose = (0.0, -0.1, math.radians(3.0))
    det = seen(pose, 0.0, mount)
    assert pixel_to_ground(det.anchor_x, det.anchor_y, mount, CAM) is None
    seg = row_segment_on_ground(det, mount, CAM, 2.0)
    (x0, y0), (x1, y1) = seg
    assert math.hypot(x1 - x0, y1 - y0) == pytest.approx(2.0, abs=0.01)
    assert on_row(seg, pose, 0.0) == pytest.approx([0.0, 0.0], abs=1e-6)


def test_segment_of_a_detection_without_a_measured_end():
    # a row object without ``eor_raw`` (a loose message, an older detector): the whole line
    det = seen((0.0, 0.0, 0.0))
    loose = SimpleNamespace(anchor_x=det.anchor_x, anchor_y=det.anchor_y,
                            bottom_x=det.bottom_x, bottom_y=det.bottom_y)
    near, far = row_segment_on_ground(loose, MOUNT, CAM, 100.0)
    assert near == pytest.approx(pixel_to_ground(det.bottom_x, det.bottom_y, MOUNT, CAM))
    assert far == pytest.approx(pixel_to_ground(det.anchor_x, det.anchor_y, MOUNT, CAM))


@pytest.mark.parametrize("pts", [(256.0, 511.0, 256.0, 0.0),      # upside down: bottom above
                                 (200.0, 300.0, 300.0, 300.0),    # flat: bottom level with A
                                 (math.nan, 0.0, 256.0, 511.0),   # NaN anchor, bottom below
                                 (256.0, 0.0, math.inf, 511.0)])
def test_segment_of_a_line_that_is_no_row_is_none(pts):
    ax, ay, bx, by = pts
    det = SimpleNamespace(anchor_x=ax, anchor_y=ay, bottom_x=bx, bottom_y=by, eor_raw=math.nan)
    assert row_segment_on_ground(det, MOUNT, CAM, 0.5) is None


# -- fit_row_line ------------------------------------------------------------------------------

def row_segments(psi, origin, n=6, step=0.4, seg=0.5):
    ux, uy = math.cos(psi), math.sin(psi)
    ox, oy = origin
    return [((ox + s * ux, oy + s * uy), (ox + (s + seg) * ux, oy + (s + seg) * uy))
            for s in np.arange(n) * step]


@pytest.mark.parametrize("psi", np.linspace(-math.pi, math.pi, 16, endpoint=False) + 0.05)
def test_fit_is_directed_near_to_far_in_any_direction(psi):
    for origin in ((0.0, 0.0), (3.0, -2.0), (-4.0, 5.0)):
        segs = row_segments(psi, origin)
        # the segments' own direction decides, not their order in the list (far ones first,
        # shuffled)
        rng = np.random.default_rng(int(1000 * (psi + 4)))
        for order in (segs, segs[::-1], [segs[i] for i in rng.permutation(len(segs))]):
            line = fit_row_line(order)
            assert math.cos(line.heading - psi) == pytest.approx(1.0, abs=1e-9), (psi, origin)
            assert line.offset(*origin, psi)[1:] == pytest.approx((0.0, 0.0), abs=1e-9)


def test_fit_of_axis_aligned_rows_centred_on_the_origin():
    # segments exactly along an axis (no x or no y extent) and ones centred on the origin: none
    # is degenerate
    for psi, (ux, uy) in ((math.pi / 2, (0.0, 1.0)), (-math.pi / 2, (0.0, -1.0)),
                          (0.0, (1.0, 0.0)), (math.pi, (-1.0, 0.0))):
        segs = [((-0.25 * ux + d * uy, -0.25 * uy - d * ux), (0.25 * ux + d * uy, 0.25 * uy - d * ux))
                for d in (-0.001, 0.0, 0.001)]
        line = fit_row_line(segs)
        assert line is not None
        assert math.cos(line.heading - psi) == pytest.approx(1.0, abs=1e-6)


def test_three_segments_are_enough_and_degenerate_ones_do_not_count():
    segs = row_segments(0.4, (1.0, 1.0), n=3)
    assert fit_row_line(segs).heading == pytest.approx(0.4, abs=1e-9)
    dot = ((2.0, 2.0), (2.0, 2.0))           # zero length
    bad = ((math.nan, 0.0), (1.0, 1.0))      # not finite
    assert fit_row_line([dot, bad, *segs]).heading == pytest.approx(0.4, abs=1e-9)
    assert fit_row_line([dot, bad, *segs[:2]]) is None
    assert fit_row_line([dot, dot, dot]) is None


# -- RowCurve and fit_row_curve ----------------------------------------------------------------

@pytest.mark.parametrize("abc", [(0.1, 0.3, 0.05), (-0.2, -0.5, -0.1), (0.0, 0.8, 0.2)])
def test_parabola_point_heading_and_curvature_agree_with_its_points(abc):
    line = RowLine(1.0, -2.0, 0.6)
    curve = RowCurve(line, *abc, 0.0, 3.0)
    a, b, c = abc
    ux, uy = math.cos(0.6), math.sin(0.6)
    for s in (0.0, 0.7, 2.0):
        x, y, h, kappa = curve.point(s)
        lat = a + b * s + c * s * s
        assert (x, y) == pytest.approx((1.0 + s * ux - lat * uy, -2.0 + s * uy + lat * ux))
        d = 1e-4  # the heading and curvature of the points themselves (finite differences)
        (x0, y0, h0, _), (x1, y1, h1, _) = curve.point(s - d), curve.point(s + d)
        assert h == pytest.approx(math.atan2(y1 - y0, x1 - x0), abs=1e-7)
        assert kappa == pytest.approx((h1 - h0) / math.hypot(x1 - x0, y1 - y0), rel=1e-5)
        assert curve.along(x, y) == pytest.approx(s)


def test_curve_fit_uses_the_line_fit_and_the_points_extent():
    rng = np.random.default_rng(3)
    segs = []
    for s in np.linspace(0.0, 3.0, 12):  # a bend of radius 8 m with noise, from (2, 1) at 0.4
        p0 = circle(2.0, 1.0, 0.4, 1 / 8.0, s)[:2]
        p1 = circle(2.0, 1.0, 0.4, 1 / 8.0, s + 0.5)[:2]
        segs.append((tuple(np.add(p0, rng.normal(0, 0.01, 2))),
                     tuple(np.add(p1, rng.normal(0, 0.01, 2)))))
    for samples in (2, 5, 9):
        curve = fit_row_curve(segs, samples)
        assert curve.line == pytest.approx(fit_row_line(segs, samples))
        # the extent along the chord: from the first segment's start to the last one's end
        assert curve.s_min == pytest.approx(curve.along(*segs[0][0]), abs=1e-9)
        assert curve.s_max == pytest.approx(curve.along(*segs[-1][1]), abs=1e-9)
        assert curve.s_max - curve.s_min == pytest.approx(3.45, abs=0.05)
        assert curve.point(1.0)[3] == pytest.approx(1 / 8.0, rel=0.3)


# -- the state machine reports the line exit's start as straight ------------------------------

def test_line_exit_starts_straight_whatever_the_last_follow_omega():
    p = StateMachineParams(rate_hz=20.0, exit_confirm_frames=1, exit=ExitParams(mode="line"))
    sm = RowStateMachine(p, controller=lambda det: Twist(0.5, 0.3), mounting=MOUNT, camera=CAM)
    t, x = 0.0, 0.0
    while x < 3.0:
        sm.on_odom(x, 0.0, t, yaw=0.0)
        sm.on_row(seen((x, 0.0, 0.0)), t)
        sm.command(t)
        x += 0.025
        t += 0.05
    det = seen((x, 0.0, 0.0), shifts=2)
    det.eor_detected, det.eor_filtered = True, 250.0
    sm.on_odom(x, 0.0, t, yaw=0.0)
    sm.on_row(det, t)
    assert sm.state == RowState.EXITING and sm.exit_line is not None
    assert sm.exit_start_command == Twist(0.5, 0.0)
