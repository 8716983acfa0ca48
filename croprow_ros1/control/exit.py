"""Exit manoeuvre at the row's end (Sec. IV-E)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .ground import pixel_to_ground
from .params import CameraIntrinsics, CameraMounting, ExitParams, RobotLimits
from .twist import ZERO, Twist, safe_twist


class ExitManoeuvre:
    """omega(t) = omega_EOR * exp(-decay * t) with v unchanged, zero twist from t >= T_e.

    ``t`` is the time since the exit started [s]; ``omega_eor`` and ``v`` are the follow command
    when it started (clamped to the limits, NaN taken as 0).
    """

    def __init__(self, v: float, omega_eor: float, params: ExitParams | None = None,
                 limits: RobotLimits | None = None):
        self.params = params or ExitParams()
        self.limits = limits or RobotLimits()
        start = safe_twist(v, omega_eor, self.limits)
        self.v, self.omega_eor = start.v, start.omega

    def done(self, t: float) -> bool:
        return not t < self.params.duration  # also True for a nan t

    def command(self, t: float) -> Twist:
        if self.done(t):
            return ZERO
        t = max(0.0, t)
        return safe_twist(self.v, self.omega_eor * math.exp(-self.params.decay * t), self.limits)


def circular_mean(angles) -> float:
    """Mean direction [rad] of ``angles`` (nan when empty)."""
    s = sum(math.sin(a) for a in angles)
    c = sum(math.cos(a) for a in angles)
    return math.atan2(s, c) if (s or c) else math.nan


def wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


class HeadingHoldExit:
    """Exit that holds the row's heading on wheel odometry (better than the paper's open loop).

    ``yaw_ref`` is the row's direction in the odometry frame: the mean odometry yaw over the last
    follow window, when vision kept the robot on the row. During the exit, v is unchanged and
    omega = heading_gain * (yaw_ref - yaw_odom), clamped to ``hold_max_omega``: the detection
    noise of the last follow commands no longer steers the robot off the row line. Without a
    fresh odometry yaw the command is zero (stale information stops the robot).
    """

    def __init__(self, v: float, yaw_ref: float, params: ExitParams | None = None,
                 limits: RobotLimits | None = None):
        self.params = params or ExitParams()
        self.limits = limits or RobotLimits()
        self.v = safe_twist(v, 0.0, self.limits).v
        self.yaw_ref = float(yaw_ref)  # nan (no row direction known): every command is zero
        self.omega_eor = 0.0  # the exit starts straight (the state machine reports it)

    def done(self, t: float) -> bool:
        return not t < self.params.duration

    def command(self, t: float, yaw: float | None = None) -> Twist:
        if self.done(t) or not math.isfinite(self.yaw_ref):
            return ZERO
        try:
            yaw = float(yaw)  # None (no odometry) raises: zero
        except (TypeError, ValueError):
            return ZERO
        if not math.isfinite(yaw):
            return ZERO
        p = self.params
        omega = p.heading_gain * wrap(self.yaw_ref - yaw)
        omega = max(-p.hold_max_omega, min(p.hold_max_omega, omega))
        return safe_twist(self.v, omega, self.limits)


class RowLine(NamedTuple):
    """A row path in the odometry frame: a point (x, y) [m] on it, its direction [rad] there,
    and optionally a bend: ``curvature`` [1/m] (left +) for ``length`` metres of arc from the
    point, then the straight tangent at the arc's end (a curved row up to its end, then the
    headland straight on). ``curvature`` 0: the straight line through the point."""

    x: float
    y: float
    heading: float
    curvature: float = 0.0
    length: float = 0.0

    @property
    def end(self) -> tuple[float, float, float]:
        """(x, y, heading) where the arc ends and the straight part begins."""
        return self.pose_at(max(0.0, self.length) if self.curvature != 0.0 else 0.0)

    def pose_at(self, along: float) -> tuple[float, float, float]:
        """(x, y, heading) ``along`` metres of path from the point: on the arc (also before the
        point, along < 0), then straight on from the arc's end."""
        k, arc = self.curvature, max(0.0, self.length)
        if k == 0.0 or arc == 0.0:
            x, y, h = self.x, self.y, self.heading
        else:
            s = min(along, arc)
            h = self.heading + k * s
            x = self.x + (math.sin(h) - math.sin(self.heading)) / k
            y = self.y - (math.cos(h) - math.cos(self.heading)) / k
            along -= s
        return x + along * math.cos(h), y + along * math.sin(h), h

    def offset(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """(along [m], cross-track error left of the path [m], heading error [rad]) of a pose
        against the path's nearest part (along: arc length from the point)."""
        return self.locate(x, y, yaw)[:3]

    def locate(self, x: float, y: float, yaw: float) -> tuple[float, float, float, float]:
        """``offset`` and the path's curvature there (0 on the straight part)."""
        k, s_arc = self.curvature, max(0.0, self.length)
        if k != 0.0 and s_arc > 0.0:
            r = 1.0 / k
            cx, cy = self.x - r * math.sin(self.heading), self.y + r * math.cos(self.heading)
            a0 = math.atan2(self.y - cy, self.x - cx)
            dphi = wrap(math.atan2(y - cy, x - cx) - a0)
            along = dphi / k
            if along <= s_arc:
                e = math.copysign(1.0, k) * (abs(r) - math.hypot(x - cx, y - cy))
                return along, e, wrap(yaw - (self.heading + k * along)), k
            ex, ey, eh = self.end
            a, e, herr = RowLine(ex, ey, eh).offset(x, y, yaw)
            return s_arc + a, e, herr, 0.0
        ux, uy = math.cos(self.heading), math.sin(self.heading)
        ax, ay = x - self.x, y - self.y
        return ax * ux + ay * uy, -ax * uy + ay * ux, wrap(yaw - self.heading), 0.0


def row_segment_on_ground(det, mount: CameraMounting, cam: CameraIntrinsics,
                          length: float) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """The detected row's ground segment in base_link [m]: from its bottom point P_r up the line
    A -> P_r for ``length`` metres on the ground, ending at the row's measured end (``eor_raw``,
    when finite) and at A. The part nearest the camera is the most accurate one: a pixel there
    covers the fewest millimetres, and a row whose end is in view bends and errs at its far end.
    None when nothing usable lies on the ground."""
    try:
        ax, ay, bx, by = (float(det.anchor_x), float(det.anchor_y), float(det.bottom_x),
                          float(det.bottom_y))
        eor = float(getattr(det, "eor_raw", math.nan))
    except (AttributeError, TypeError, ValueError):
        return None
    if not all(math.isfinite(v) for v in (ax, ay, bx, by)) or not by > ay:
        return None
    near = pixel_to_ground(bx, by, mount, cam)
    if near is None:
        return None
    top = ay if not math.isfinite(eor) else min(by, max(ay, eor))

    def at(y: float) -> tuple[float, float] | None:
        return pixel_to_ground(ax + (bx - ax) * (y - ay) / (by - ay), y, mount, cam)

    def dist(p) -> float:
        return math.inf if p is None else math.hypot(p[0] - near[0], p[1] - near[1])

    far = at(top)
    if dist(far) > length:
        lo, hi = top, by  # bisect the image row at ``length`` (the distance falls with y)
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if dist(at(mid)) > length:
                lo = mid
            else:
                hi = mid
        far = at(hi)
    if far is None or dist(far) < 0.05:
        return None
    return near, far


#: a row's end measured farther ahead than this [m] is not used (a pixel near the horizon)
MAX_END_AHEAD = 12.0


def row_end_ahead(det, mount: CameraMounting, cam: CameraIntrinsics,
                  raw: bool = False) -> float | None:
    """How far ahead of base_link [m] the row ends, on the ground: the filtered end of row
    (``eor_filtered``, an image row in scan space; ``raw``: this frame's own ``eor_raw``)
    through the camera geometry (the camera pitches about its x axis: the distance ahead
    depends on the image row alone). None when there is no finite end of row or its image row
    lies beyond ``MAX_END_AHEAD`` (at or above the horizon)."""
    try:
        y = float(det.eor_raw if raw else det.eor_filtered)
    except (AttributeError, TypeError, ValueError):
        return None
    if not math.isfinite(y):
        return None
    g = pixel_to_ground(cam.cx, y, mount, cam)
    if g is None or not (0.0 < g[0] <= MAX_END_AHEAD):
        return None
    return float(g[0])


def _segment_points(segments, samples: int):
    pts, ux, uy = [], 0.0, 0.0
    for (x0, y0), (x1, y1) in segments:
        n = math.hypot(x1 - x0, y1 - y0)
        if not (math.isfinite(n) and n > 0):
            continue
        ux += (x1 - x0) / n
        uy += (y1 - y0) / n
        pts.extend((x0 + k * (x1 - x0), y0 + k * (y1 - y0)) for k in np.linspace(0, 1, samples))
    return pts, ux, uy


def fit_row_line(segments, samples: int = 5) -> RowLine | None:
    """The least-squares line (total least squares) through ``samples`` evenly spaced points of
    each ground segment ((x0, y0), (x1, y1)) in the odometry frame, directed like the segments'
    mean direction (near -> far: the travel direction); None for fewer than 3 segments."""
    pts, ux, uy = _segment_points(segments, samples)
    if len(pts) < 3 * samples:
        return None
    p = np.asarray(pts, float)
    c = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - c, full_matrices=False)
    d = vt[0]
    if d[0] * ux + d[1] * uy < 0:
        d = -d
    return RowLine(float(c[0]), float(c[1]), float(math.atan2(d[1], d[0])))


def _length(seg) -> float:
    (x0, y0), (x1, y1) = seg
    return math.hypot(x1 - x0, y1 - y0)


def _midpoint_distance(seg, ref) -> float:
    """Distance of ``seg``'s midpoint from the line through ``ref`` (of non-zero length) [m]."""
    (r0x, r0y), (r1x, r1y) = ref
    (x0, y0), (x1, y1) = seg
    line = RowLine(r0x, r0y, math.atan2(r1y - r0y, r1x - r0x))
    return abs(line.offset(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0)[1])


def followed_row_segments(segments, max_jump: float, newest: int = 5) -> list:
    """The ground segments (oldest first) of the row the robot followed last.

    A robot that converges from a large start error onto the neighbouring row, or a tracker
    that switched rows, leaves segments of two rows, ``row spacing`` apart, in the history; a
    line through both is neither row. The reference is the segment among the ``newest`` that
    most of them agree with (a false row in the last frames does not become the reference);
    walking back from it, a segment whose midpoint lies more than ``max_jump`` from the last
    accepted segment's line is another row (or a false detection) and is left out, so a bend
    (a few mm between neighbouring frames) is kept and a row change (a row spacing) is cut.
    Segments newer than the reference are kept when they agree with it; segments without a
    finite length are dropped."""
    segs = [s for s in segments if len(s) == 2 and 0 < _length(s) < math.inf]
    if len(segs) < 2:
        return segs
    tail = list(range(max(0, len(segs) - newest), len(segs)))
    support = [sum(_midpoint_distance(segs[j], segs[i]) <= max_jump for j in tail) for i in tail]
    best = max(support)
    ref_i = max(i for i, n in zip(tail, support) if n == best)  # the newest best-supported
    kept = [segs[ref_i]]
    ref = segs[ref_i]
    for s in reversed(segs[:ref_i]):
        if _midpoint_distance(s, ref) <= max_jump:
            kept.append(s)
            ref = s
    kept.reverse()
    kept.extend(s for s in segs[ref_i + 1:] if _midpoint_distance(s, segs[ref_i]) <= max_jump)
    return kept


class RowCurve(NamedTuple):
    """A row fitted as a parabola in the frame of its straight line (``line``): the lateral
    offset l(s) = a + b s + c s^2 at the distance s along ``line`` from its point; the points'
    extent along it [s_min, s_max]."""

    line: RowLine
    a: float
    b: float
    c: float
    s_min: float
    s_max: float

    def point(self, s: float) -> tuple[float, float, float, float]:
        """(x, y, heading, curvature) of the fitted row at ``s``."""
        ln = self.line
        ux, uy = math.cos(ln.heading), math.sin(ln.heading)
        lat = self.a + self.b * s + self.c * s * s
        slope = self.b + 2.0 * self.c * s
        kappa = 2.0 * self.c / (1.0 + slope * slope) ** 1.5
        return (ln.x + s * ux - lat * uy, ln.y + s * uy + lat * ux, ln.heading + math.atan(slope),
                kappa)

    def along(self, x: float, y: float) -> float:
        ln = self.line
        return (x - ln.x) * math.cos(ln.heading) + (y - ln.y) * math.sin(ln.heading)


def fit_row_curve(segments, samples: int = 5) -> RowCurve | None:
    """``fit_row_line`` and, in its frame, the least-squares parabola through the same points
    (a curved row: the line is its chord); None as ``fit_row_line`` or when the points span
    less than 0.5 m along the line."""
    line = fit_row_line(segments, samples)
    if line is None:
        return None
    p = np.asarray(_segment_points(segments, samples)[0], float)
    ux, uy = math.cos(line.heading), math.sin(line.heading)
    s = (p[:, 0] - line.x) * ux + (p[:, 1] - line.y) * uy
    lat = -(p[:, 0] - line.x) * uy + (p[:, 1] - line.y) * ux
    if float(s.max() - s.min()) < 0.5:
        return None
    c, b, a = np.polyfit(s, lat, 2)
    return RowCurve(line, float(a), float(b), float(c), float(s.min()), float(s.max()))


def direction_curvature(segments, line: RowLine) -> float:
    """How the rows' own direction turns along ``line`` [1/m]: the least-squares slope of each
    ground segment's direction (near -> far, against the line's heading) over its near point's
    distance along the line; 0 for fewer than 3 segments or a spread under 0.5 m. A bent row turns
    the segments with it; a robot converging onto a row turns its own path, not the row it sees
    (each segment is the row seen from the robot, placed by the odometry pose of its frame)."""
    ux, uy = math.cos(line.heading), math.sin(line.heading)
    s, d = [], []
    for (x0, y0), (x1, y1) in segments:
        if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or (x0, y0) == (x1, y1):
            continue
        s.append((x0 - line.x) * ux + (y0 - line.y) * uy)
        d.append(wrap(math.atan2(y1 - y0, x1 - x0) - line.heading))
    if len(s) < 3 or max(s) - min(s) < 0.5:
        return 0.0
    return float(np.polyfit(np.asarray(s), np.asarray(d), 1)[0])


class RowLineExit:
    """Exit along the row line estimated at its start (mode ``line``, the default).

    ``line`` is the row in the odometry frame, fitted at the exit's start to the ground segments
    of the last good rows (their image lines through the camera geometry, placed by the odometry
    pose of their frames): it holds the row's own direction and position, not the robot's
    heading of the last follow second, so an offset or heading error left at the exit's start
    is corrected instead of carried through the headland; a curved row's line bends (its
    ``curvature`` up to the row's end, then straight on). During the exit v is unchanged and
    omega = v * curvature (where the path bends) + heading_gain * (desired - heading error),
    desired = -atan(lateral_gain * cross-track error) bounded by ``line_max_correction_deg``,
    |omega| <= ``hold_max_omega``. Without a fresh
    odometry pose the command is zero (stale information stops the robot).
    """

    def __init__(self, v: float, line: RowLine, params: ExitParams | None = None,
                 limits: RobotLimits | None = None):
        self.params = params or ExitParams()
        self.limits = limits or RobotLimits()
        self.v = safe_twist(v, 0.0, self.limits).v
        self.line = line
        self.omega_eor = 0.0

    def done(self, t: float) -> bool:
        return not t < self.params.duration

    def command(self, t: float, pose=None) -> Twist:
        if self.done(t) or pose is None:
            return ZERO
        try:
            x, y, yaw = (float(v) for v in pose)
        except (TypeError, ValueError):
            return ZERO
        if not all(math.isfinite(v) for v in (x, y, yaw, *self.line)):
            return ZERO
        p = self.params
        _, e, herr, kappa = self.line.locate(x, y, yaw)
        bound = math.radians(p.line_max_correction_deg)
        desired = max(-bound, min(bound, -math.atan(p.line_lateral_gain * e)))
        omega = self.v * kappa + p.heading_gain * wrap(desired - herr)
        omega = max(-p.hold_max_omega, min(p.hold_max_omega, omega))
        return safe_twist(self.v, omega, self.limits)
