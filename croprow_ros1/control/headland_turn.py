"""Headland turn into the next row on wheel odometry, and the footprint checks that plan it.

Pure Python (no rospy). The turn is planned once, at the end of the exit, in a *row frame* fixed
in the odometry frame: origin at base_link's odometry position then, x along the row just left
(the row's heading in odometry, held during the exit), y to its left (REP-103). The row just
left is the line y = 0; the target row, ``step`` rows over, is the line y = step * spacing,
driven in the opposite direction (heading pi). The row ends lie at x = ``row_end`` (< 0:
behind the robot) give or take ``TurnParams.row_end_uncertainty`` (where the exit started
depends on the perception): the checks take the worst case of each, the row ends as near the
robot as they may be for the wheels' clearance (``TurnPlan.row_end_x`` = row_end +
uncertainty) and the headland edge as near as it may be (``TurnPlan.headland_x`` = row_end -
uncertainty + headland_depth).

Turn types (``TurnParams.turn_type``):

- ``u``: straight to the turn point, an arc of radius r through 90 deg, a straight across the
  headland of |Y| - 2 r (none for the semicircle r = |Y| / 2), an arc through 90 deg;
- ``pivot``: straight to the turn point, turn on the spot through 90 deg (skid steer), straight
  across |Y|, turn on the spot through 90 deg; the tightest turn, for a narrow headland or a
  row step below twice the smallest radius;
- ``auto``: the U turn when r >= ``min_radius`` and its footprint fits the headland, else the
  pivot turn, else no turn (the plan says why).

The turn point (where the turn leaves the row line) is the one nearest the robot's position at
the plan (reversing along the row line if needed) whose swept footprint keeps every part of the
robot within the headland (minus ``margin``) and every wheel that is off the row direction
(> 3 deg) clear of the row ends by ``margin``.

``TurnTracker`` drives a plan closed-loop on the odometry pose (not open-loop timing): on lines
and arcs omega = v kappa + heading_gain * wrap(desired - heading), desired = the path's heading -
atan(lateral_gain * cross-track error) (its sign flipped when reversing); a pivot turns at
``pivot_omega`` (slower within 10 deg) to its heading. A segment ends when its progress along
the path (odometry) reaches its length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from .ground import pixel_to_ground, row_on_ground
from .params import CameraIntrinsics, CameraMounting, RobotLimits, TurnParams
from .twist import ZERO, Twist, safe_twist

#: a pose whose heading is within this of the row direction (either way) has its wheels
#: between the rows; otherwise its wheels must stay clear of the row ends [rad]
ALIGNED = math.radians(3.0)
#: a pivot is done within this of its heading [rad]
PIVOT_TOL = math.radians(1.0)


def wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


# -- segments (row frame) ---------------------------------------------------------------------

@dataclass(frozen=True)
class Line:
    """From ``a`` to ``b`` (row frame [m]); ``reverse``: driven backwards."""

    a: tuple[float, float]
    b: tuple[float, float]
    reverse: bool = False

    @property
    def length(self) -> float:
        return math.hypot(self.b[0] - self.a[0], self.b[1] - self.a[1])

    @property
    def direction(self) -> float:
        """Direction of travel a -> b [rad]."""
        return math.atan2(self.b[1] - self.a[1], self.b[0] - self.a[0])

    @property
    def heading(self) -> float:
        """The robot's heading on it [rad]."""
        return wrap(self.direction + (math.pi if self.reverse else 0.0))

    def sample(self, n: int) -> list[tuple[float, float, float]]:
        h = self.heading
        return [(self.a[0] + t * (self.b[0] - self.a[0]), self.a[1] + t * (self.b[1] - self.a[1]),
                 h) for t in np.linspace(0.0, 1.0, max(2, n))]


@dataclass(frozen=True)
class Arc:
    """Arc of ``radius`` about ``centre`` from polar angle ``phi0`` through ``sweep`` [rad]
    (> 0: counter-clockwise, a left turn), driven forwards."""

    centre: tuple[float, float]
    radius: float
    phi0: float
    sweep: float

    @property
    def length(self) -> float:
        return abs(self.sweep) * self.radius

    @property
    def turn(self) -> float:
        return 1.0 if self.sweep > 0 else -1.0

    def pose(self, t: float) -> tuple[float, float, float]:
        phi = self.phi0 + t * self.sweep
        return (self.centre[0] + self.radius * math.cos(phi),
                self.centre[1] + self.radius * math.sin(phi),
                wrap(phi + self.turn * math.pi / 2))

    def sample(self, n: int) -> list[tuple[float, float, float]]:
        return [self.pose(t) for t in np.linspace(0.0, 1.0, max(2, n))]


@dataclass(frozen=True)
class Pivot:
    """Turn on the spot at ``at`` from ``h0`` through ``sweep`` [rad] (> 0: left)."""

    at: tuple[float, float]
    h0: float
    sweep: float

    @property
    def length(self) -> float:
        return 0.0

    @property
    def heading(self) -> float:
        return wrap(self.h0 + self.sweep)

    def sample(self, n: int) -> list[tuple[float, float, float]]:
        return [(self.at[0], self.at[1], wrap(self.h0 + t * self.sweep))
                for t in np.linspace(0.0, 1.0, max(2, n))]




# -- footprint ----------------------------------------------------------------------------------

def body_corners(pose, p: TurnParams) -> np.ndarray:
    """(4, 2) corners of the robot's rectangle at ``pose`` (x, y, heading)."""
    hl, hw = p.body_length / 2, p.body_width / 2
    local = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]])
    return _to_frame(pose, local)


def wheel_corners(pose, p: TurnParams) -> np.ndarray:
    """(4 wheels, 4 corners, 2) of the tyres' ground rectangles (diameter x width)."""
    out = []
    for sx in (1, -1):
        for sy in (1, -1):
            cx, cy = sx * p.wheel_base / 2, sy * p.track_width / 2
            dx, dy = p.wheel_diameter / 2, p.wheel_width / 2
            local = np.array([[cx + dx, cy + dy], [cx + dx, cy - dy], [cx - dx, cy - dy],
                              [cx - dx, cy + dy]])
            out.append(_to_frame(pose, local))
    return np.array(out)


def _to_frame(pose, local: np.ndarray) -> np.ndarray:
    x, y, h = pose
    c, s = math.cos(h), math.sin(h)
    return np.column_stack([x + c * local[:, 0] - s * local[:, 1],
                            y + s * local[:, 0] + c * local[:, 1]])


def aligned(heading: float) -> bool:
    """The heading runs along the rows (either way): the wheels are between the rows."""
    return min(abs(wrap(heading)), abs(wrap(heading - math.pi))) <= ALIGNED


# -- plan -------------------------------------------------------------------------------------

@dataclass
class TurnPlan:
    """A headland turn: ``segments`` in the row frame, which ``origin`` (x, y, yaw of the row
    frame in the odometry frame) places; ``ok`` False (no segments) when no turn fits, with
    ``reason``."""

    origin: tuple[float, float, float]
    step: int
    target_y: float
    row_end_x: float
    headland_x: float
    kind: str = ""
    radius: float = math.nan
    turn_x: float = 0.0              # x of the turn point (the turn ends at (turn_x, target_y))
    segments: list = field(default_factory=list)
    ok: bool = False
    reason: str = ""
    max_x: float = math.nan          # farthest footprint point (row frame) [m]
    min_wheel_x: float = math.nan    # nearest off-direction wheel point to the rows [m]

    def to_row_frame(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """An odometry pose in the row frame."""
        ox, oy, oh = self.origin
        c, s = math.cos(oh), math.sin(oh)
        dx, dy = x - ox, y - oy
        return c * dx + s * dy, -s * dx + c * dy, wrap(yaw - oh)

    def to_odom(self, x: float, y: float, h: float) -> tuple[float, float, float]:
        ox, oy, oh = self.origin
        c, s = math.cos(oh), math.sin(oh)
        return ox + c * x - s * y, oy + s * x + c * y, wrap(h + oh)

    def poses(self, per_metre: int = 40) -> list[tuple[float, float, float]]:
        """Sampled poses of the whole plan (row frame)."""
        out = []
        for seg in self.segments:
            n = 24 if isinstance(seg, Pivot) else int(seg.length * per_metre) + 2
            out.extend(seg.sample(n))
        return out

    @property
    def length(self) -> float:
        return sum(seg.length for seg in self.segments)


def _u_segments(x1: float, y_target: float, r: float) -> list:
    side = 1.0 if y_target > 0 else -1.0
    Y = abs(y_target)
    segs: list = []
    # first quarter: from (x1, 0) heading 0, centre to the turn side
    c1 = (x1, side * r)
    segs.append(Arc(c1, r, -side * math.pi / 2, side * math.pi / 2))
    across = Y - 2 * r
    p1 = (x1 + r, side * r)
    if across > 1e-6:
        p2 = (x1 + r, side * (r + across))
        segs.append(Line(p1, p2))
    c2 = (x1, side * (Y - r))
    segs.append(Arc(c2, r, 0.0, side * math.pi / 2))
    return segs


def _pivot_segments(x1: float, y_target: float) -> list:
    side = 1.0 if y_target > 0 else -1.0
    return [Pivot((x1, 0.0), 0.0, side * math.pi / 2),
            Line((x1, 0.0), (x1, y_target)),
            Pivot((x1, y_target), side * math.pi / 2, side * math.pi / 2)]


def _footprint(segments: list, p: TurnParams) -> tuple[float, float]:
    """(largest x of any body corner, smallest x of a wheel corner whose pose is off the row
    direction) over the turn's segments."""
    max_x, min_wx = -math.inf, math.inf
    for seg in segments:
        n = 24 if isinstance(seg, Pivot) else int(seg.length * 40) + 2
        for pose in seg.sample(n):
            max_x = max(max_x, float(body_corners(pose, p)[:, 0].max()))
            if not aligned(pose[2]):
                min_wx = min(min_wx, float(wheel_corners(pose, p)[:, :, 0].min()))
    return max_x, min_wx


def headland_limit(row_end: float, p: TurnParams) -> float:
    """The farthest any part of the robot may reach along the row [m]: the headland's edge
    counted from row ends at ``row_end`` as near as they may be (less ``row_end_uncertainty``),
    less ``margin``."""
    return row_end - p.row_end_uncertainty + p.headland_depth - p.margin


def plan_turn(origin, step: int, row_end_x: float, params: TurnParams,
              headland_from: float | None = None) -> TurnPlan:
    """Plan the turn ``step`` rows over (+ left) from the robot at the row frame's origin.

    ``origin``: (x, y, yaw) of the row frame in the odometry frame (the robot's odometry
    position at the exit's end and the row's heading); ``row_end_x``: the row ends' nominal x in
    the row frame [m] (<= 0 when the robot is past them), uncertain by
    ``params.row_end_uncertainty`` either way. ``headland_from``: a nearer x where the row may
    have ended (an exit aborted as a false end of row measured it there): the headland's depth
    counts from it, while the wheels keep clear of ``row_end_x``."""
    p = params
    y_t = step * p.row_spacing
    u = p.row_end_uncertainty
    start = row_end_x if headland_from is None else min(row_end_x, headland_from)
    plan = TurnPlan(tuple(float(v) for v in origin), int(step), y_t, float(row_end_x + u),
                    float(start - u + p.headland_depth))
    if not all(math.isfinite(v) for v in (*plan.origin, row_end_x, start)):
        plan.reason = "no usable odometry pose for the turn"
        return plan
    half = abs(y_t) / 2.0
    r = p.turn_radius if p.turn_radius > 0 else half
    kinds = []
    if p.turn_type in ("auto", "u"):
        if r > half + 1e-9:
            why = f"U-turn radius {r:.2f} m > half the row step ({half:.2f} m)"
        elif r < p.min_radius - 1e-9:
            why = f"U-turn radius {r:.2f} m < min_radius {p.min_radius:.2f} m"
        else:
            why = ""
            kinds.append("u")
        if why and p.turn_type == "u":
            plan.reason = why
            return plan
    if p.turn_type in ("auto", "pivot"):
        kinds.append("pivot")
    limit = headland_limit(start, p)
    clear = plan.row_end_x + p.margin
    reasons = []
    for kind in kinds:
        def make(x1, k=kind):
            return _u_segments(x1, y_t, r) if k == "u" else _pivot_segments(x1, y_t)
        # the whole turn moves with x1: its footprint extent is linear in x1
        max0, minw0 = _footprint(make(0.0), p)
        lo = clear - minw0        # x1 >= lo keeps the off-direction wheels clear of the rows
        hi = limit - max0         # x1 <= hi keeps the robot inside the headland
        if lo > hi + 1e-9:
            need = max0 - minw0 + 2 * p.margin + 2 * u
            given = (f"{p.headland_depth:.2f} m given" if start == row_end_x else
                     f"{p.headland_depth - (row_end_x - start):.2f} m left of "
                     f"{p.headland_depth:.2f} m past a row end measured "
                     f"{row_end_x - start:.2f} m before (an exit aborted as a false end of "
                     f"row: the headland may begin there)")
            reasons.append(f"{kind} turn needs a {need:.2f} m headland, {given}")
            continue
        x1 = min(max(0.0, lo), hi)  # nearest feasible turn point to the robot (reverse if > 0 fails)
        segs = make(x1)
        lead = Line((0.0, 0.0), (x1, 0.0), reverse=x1 < 0) if abs(x1) > 1e-3 else None
        plan.segments = ([lead] if lead else []) + segs
        plan.kind = kind
        plan.turn_x = x1
        plan.radius = r if kind == "u" else 0.0
        plan.max_x, plan.min_wheel_x = max0 + x1, minw0 + x1
        plan.ok = True
        plan.reason = (f"{kind} turn {'left' if step > 0 else 'right'} by {abs(step)} row"
                       f"{'s' if abs(step) != 1 else ''}"
                       + (f", radius {r:.2f} m" if kind == "u" else "")
                       + f", turn point {x1:+.2f} m")
        return plan
    plan.reason = "; ".join(reasons) or "no turn type allowed"
    return plan


# -- tracking ---------------------------------------------------------------------------------

class TurnTracker:
    """Follows a :class:`TurnPlan` on the odometry pose; ``command(x, y, yaw)`` per control tick
    gives the twist (zero once done or for a non-finite pose)."""

    def __init__(self, plan: TurnPlan, params: TurnParams, limits: RobotLimits | None = None):
        self.plan, self.params = plan, params
        self.limits = limits or RobotLimits()
        self.index = 0
        self._swept = 0.0
        self._last_phi = math.nan
        self.cross_track = 0.0

    @property
    def done(self) -> bool:
        return not self.plan.ok or self.index >= len(self.plan.segments)

    @property
    def segment(self):
        return None if self.done else self.plan.segments[self.index]

    def _next(self) -> None:
        self.index += 1
        self._swept = 0.0
        self._last_phi = math.nan

    def command(self, x: float, y: float, yaw: float) -> Twist:
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            return ZERO
        pose = self.plan.to_row_frame(x, y, yaw)
        for _ in range(len(self.plan.segments) + 1):
            if self.done:
                return ZERO
            cmd = self._segment_command(self.segment, pose)
            if cmd is not None:
                return cmd
            self._next()
        return ZERO

    def _segment_command(self, seg, pose) -> Twist | None:
        p, lim = self.params, self.limits
        px, py, h = pose
        if isinstance(seg, Pivot):
            err = wrap(seg.heading - h)
            if abs(err) <= PIVOT_TOL:
                return None
            w = p.pivot_omega if abs(err) > math.radians(10) else max(
                0.25, p.pivot_omega * abs(err) / math.radians(10))
            return safe_twist(0.0, math.copysign(min(w, lim.max_omega), err), lim)
        if isinstance(seg, Line):
            d = seg.direction
            ux, uy = math.cos(d), math.sin(d)
            ax, ay = px - seg.a[0], py - seg.a[1]
            along = ax * ux + ay * uy
            if along >= seg.length - 1e-3:
                return None
            e = -ax * uy + ay * ux            # left of the direction of travel
            kappa, sign = 0.0, (-1.0 if seg.reverse else 1.0)
            path_h = seg.heading
            v = p.speed
        else:  # Arc
            cx, cy = seg.centre
            phi = math.atan2(py - cy, px - cx)
            if math.isfinite(self._last_phi):
                self._swept += seg.turn * wrap(phi - self._last_phi)
            else:
                self._swept = seg.turn * wrap(phi - seg.phi0)
            self._last_phi = phi
            if self._swept >= abs(seg.sweep) - 1e-3:
                return None
            dist = math.hypot(px - cx, py - cy)
            e = seg.turn * (seg.radius - dist)  # left of travel: towards the centre on a left arc
            kappa, sign = seg.turn / seg.radius, 1.0
            path_h = wrap(phi + seg.turn * math.pi / 2)
            v = min(p.speed, 0.8 * lim.max_omega * seg.radius)
        self.cross_track = e
        desired = wrap(path_h - sign * math.atan(p.lateral_gain * e))
        v_signed = sign * v
        omega = v_signed * kappa + p.heading_gain * wrap(desired - h)
        return safe_twist(v_signed, omega, lim)


class LineHold:
    """Drive along a line of the row frame (a point and a heading) at ``speed`` on odometry,
    with the tracker's law (ACQUIRING's blind approach along the target row)."""

    def __init__(self, plan: TurnPlan, point: tuple[float, float], heading: float,
                 params: TurnParams, speed: float, limits: RobotLimits | None = None):
        self.plan, self.params, self.speed = plan, params, speed
        self.point, self.heading = point, heading
        self.limits = limits or RobotLimits()

    def offset(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """(along, cross-track error left of travel [m], heading error [rad]) of an odometry
        pose."""
        px, py, h = self.plan.to_row_frame(x, y, yaw)
        ux, uy = math.cos(self.heading), math.sin(self.heading)
        ax, ay = px - self.point[0], py - self.point[1]
        return ax * ux + ay * uy, -ax * uy + ay * ux, wrap(h - self.heading)

    def command(self, x: float, y: float, yaw: float) -> Twist:
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            return ZERO
        _, e, herr = self.offset(x, y, yaw)
        p = self.params
        desired_err = -math.atan(p.lateral_gain * e)
        omega = p.heading_gain * wrap(desired_err - herr)
        return safe_twist(self.speed, omega, self.limits)


def row_in_base_link(det, intrinsics: CameraIntrinsics, mounting: CameraMounting,
                     max_range: float = 15.0) -> tuple[float, float] | None:
    """The detected row line on the ground in base_link: (lateral offset at base_link [m], +
    left; heading of the row's direction to the robot's x axis [rad], + counter-clockwise),
    from the image line's nearest and farthest ground points (a straight image line is a
    straight ground line under the pinhole model); None when less than a pixel row of it lies
    on the ground or the detection is not finite."""
    try:
        pts = row_on_ground((float(det.anchor_x), float(det.anchor_y)),
                            (float(det.bottom_x), float(det.bottom_y)), mounting, intrinsics,
                            n=16, max_range=max_range)
    except (AttributeError, TypeError, ValueError):
        return None
    if len(pts) < 2:
        return None
    (x0, y0), (x1, y1) = min(pts), max(pts)   # nearest and farthest ahead
    if not x1 - x0 > 1e-3:
        return None
    slope = (y1 - y0) / (x1 - x0)
    lateral = y0 - slope * x0
    heading = math.atan(slope)
    return (lateral, heading) if math.isfinite(lateral) and math.isfinite(heading) else None


def bent_row_reading(kappa: float, det, intrinsics: CameraIntrinsics, mounting: CameraMounting,
                     n: int = 16) -> tuple[float, float] | None:
    """What ``row_in_base_link`` reads of a row bent by ``kappa`` [1/m] (+ left) that runs
    through base_link along the robot's heading: the scan fits one straight image line to the
    row between the detection's anchor and bottom image rows (least squares over the image
    rows), a chord of the bend, which reads beside base_link and turned towards the bend (a
    R 40 m row under the default camera: about 6 cm and 3.5 deg) although the robot is on it.
    None when the detection's rows are not finite or too little of them lies on the ground."""
    try:
        top, bottom = float(det.anchor_y), float(det.bottom_y)
    except (AttributeError, TypeError, ValueError):
        return None
    if not (math.isfinite(kappa) and math.isfinite(top) and math.isfinite(bottom)
            and bottom > top):
        return None
    vs, us = [], []
    for v in np.linspace(top, bottom, n):
        g0 = pixel_to_ground(intrinsics.cx, v, mounting, intrinsics)
        g1 = pixel_to_ground(intrinsics.cx + 1.0, v, mounting, intrinsics)
        if g0 is None or g1 is None or not g1[1] != g0[1]:
            continue
        # the camera pitches about its x axis: an image row is one distance ahead, and the
        # lateral offset on it is linear in the image column
        us.append(intrinsics.cx + (0.5 * kappa * g0[0] ** 2 - g0[1]) / (g1[1] - g0[1]))
        vs.append(v)
    if len(vs) < 2:
        return None
    b, a = np.polyfit(vs, us, 1)
    chord = SimpleNamespace(anchor_x=a + b * top, anchor_y=top, bottom_x=a + b * bottom,
                            bottom_y=bottom)
    return row_in_base_link(chord, intrinsics, mounting)
