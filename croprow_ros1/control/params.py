"""Typed, validated parameters of the controllers, the exit manoeuvre and the row-end state machine.

Every dataclass validates itself on construction and raises ``ValueError`` on a bad value (fail
fast: a mistyped launch-file parameter must not reach the wheels). Each field's
default, type, range, unit and description are its spec (``croprow_ros1.params.param``).
Sign conventions follow ROS REP-103: base_link x forward, y left, z up; a positive angular velocity
turns the robot to the left (counter-clockwise seen from above).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .. import SCAN_SIZE
from ..params import ParamError, check, check_range, param

#: clearpath husky_velocity_controller caps (docs/requirements.md "Husky facts").
HUSKY_MAX_V = 1.0       # [m/s]
HUSKY_MAX_OMEGA = 2.0   # [rad/s]
#: Default constant forward speed of both steering laws [m/s].
FOLLOW_SPEED = 0.5

#: Nominal RealSense D435i colour camera at 640x480 (docs/requirements.md "Camera"): K with
#: fx = fy = 610 px and the principal point at the image centre. Used until a camera_info
#: arrives and by the simulator and the test bags; the real intrinsics come from camera_info.
D435I_WIDTH, D435I_HEIGHT = 640, 480
D435I_FOCAL_PX = 610.0
#: exit manoeuvres: track the row line estimated at the exit's start on odometry (default), hold
#: the robot's heading on odometry, or the paper's decaying omega
EXIT_MODES = ("line", "hold", "decay")


def d435i_k(width: int = D435I_WIDTH, height: int | None = None) -> list[float]:
    """Row-major K of the nominal D435i colour camera at ``width`` x ``height`` px (square
    pixels, focal length scaled from 610 px at 640 px width, principal point at the image
    centre; ``height`` defaults to the 4:3 one)."""
    f = D435I_FOCAL_PX * width / D435I_WIDTH
    if height is None:
        height = width * D435I_HEIGHT / D435I_WIDTH
    return [f, 0.0, (width - 1) / 2.0, 0.0, f, (height - 1) / 2.0, 0.0, 0.0, 1.0]


@dataclass(frozen=True)
class RobotLimits:
    """Velocity limits every output twist is clamped to (defaults: the Husky's controller caps)."""

    max_v: float = param(HUSKY_MAX_V, "speed limit |v| (Husky cap 1.0)", "m/s",
                         lo=0.0, hi=HUSKY_MAX_V, lo_open=True, tunable=True)
    max_omega: float = param(HUSKY_MAX_OMEGA, "yaw-rate limit |omega| (Husky cap 2.0)", "rad/s",
                             lo=0.0, hi=HUSKY_MAX_OMEGA, lo_open=True, tunable=True)

    def __post_init__(self):
        check(self)


#: Plausible camera_info: the smallest image side, the field-of-view range and the largest
#: fx/fy ratio a real pinhole camera (lens distortion aside) can have.
MIN_CAMERA_SIDE = 32        # [px]
FOV_RANGE_DEG = (5.0, 170.0)  # [deg] horizontal and vertical
MAX_PIXEL_ASPECT = 2.0      # [-] max(fx/fy, fy/fx)


def check_camera_info(k, width: int, height: int) -> None:
    """Raise ParamError (a ValueError) unless the row-major ``K`` and the image size describe a
    plausible camera: finite, K = [fx s cx; 0 fy cy; 0 0 1] with fx, fy > 0, both sides >=
    MIN_CAMERA_SIDE, the principal point inside the image, horizontal and vertical fields of
    view in FOV_RANGE_DEG and square-ish pixels. A 2x2 camera_info with a 640x480 K, or K entries
    of 1e-9, would otherwise steer the robot through nonsense intrinsics."""
    k = [float(x) for x in k]
    if len(k) != 9 or not all(math.isfinite(x) for x in k):
        raise ParamError("camera_info", f"K must be 9 finite numbers, got {k}")
    try:
        w, h = int(width), int(height)
    except (TypeError, ValueError):
        raise ParamError("camera_info", f"size must be integers, got {width!r}x{height!r}"
                         ) from None
    if w < MIN_CAMERA_SIDE or h < MIN_CAMERA_SIDE:
        raise ParamError("camera_info", f"size {w}x{h} is implausible (min side "
                                        f"{MIN_CAMERA_SIDE} px)")
    fx, fy, cx, cy = k[0], k[4], k[2], k[5]
    if not (fx > 0 and fy > 0):
        raise ParamError("camera_info", f"K has fx={fx:g}, fy={fy:g}; both must be > 0 "
                                        "(an uncalibrated camera publishes zeros)")
    if abs(k[8] - 1.0) > 1e-6 or any(abs(k[i]) > 1e-6 for i in (3, 6, 7)):
        raise ParamError("camera_info", f"K is not [fx s cx; 0 fy cy; 0 0 1]: {k}")
    if not (-0.5 <= cx <= w - 0.5 and -0.5 <= cy <= h - 0.5):
        raise ParamError("camera_info", f"principal point ({cx:g}, {cy:g}) lies outside the "
                                        f"{w}x{h} image: K and the size do not belong together")
    lo, hi = FOV_RANGE_DEG
    for axis, size, f in (("horizontal", w, fx), ("vertical", h, fy)):
        fov = math.degrees(2.0 * math.atan(size / (2.0 * f)))
        if not lo <= fov <= hi:
            raise ParamError("camera_info", f"{axis} field of view {fov:.1f} deg (f = {f:g} px "
                                            f"for {size} px) is outside [{lo:g}, {hi:g}] deg")
    if max(fx / fy, fy / fx) > MAX_PIXEL_ASPECT:
        raise ParamError("camera_info", f"fx/fy = {fx / fy:.3g} is implausible")


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in the scan space (the full image resized to ``width`` x ``height``).
    The defaults are the nominal D435i's (``d435i_640x480``)."""

    fx: float = param(D435I_FOCAL_PX * SCAN_SIZE / D435I_WIDTH, "focal length along x", "px",
                      lo=0.0, lo_open=True)
    fy: float = param(D435I_FOCAL_PX * SCAN_SIZE / D435I_HEIGHT, "focal length along y", "px",
                      lo=0.0, lo_open=True)
    cx: float = param((SCAN_SIZE - 1) / 2.0, "principal point x", "px")
    cy: float = param((SCAN_SIZE - 1) / 2.0, "principal point y", "px")
    width: int = param(SCAN_SIZE, "scan-space width", "px", lo=2)
    height: int = param(SCAN_SIZE, "scan-space height", "px", lo=2)

    def __post_init__(self):
        check(self)

    @classmethod
    def from_camera_info(cls, k, width: int, height: int, scan_size: int = SCAN_SIZE
                         ) -> CameraIntrinsics:
        """Intrinsics of a ``camera_info`` (row-major 3x3 ``K``, image ``width`` x ``height``)
        scaled to the ``scan_size`` square scan space (the full image resized, as cv2.resize
        does: pixel centres map by u' = (u + 0.5) * s - 0.5)."""
        k = [float(x) for x in k]
        if len(k) != 9:
            raise ParamError("K", f"must have 9 elements, got {len(k)}")
        check_camera_info(k, width, height)
        sx, sy = scan_size / float(width), scan_size / float(height)
        return cls(fx=k[0] * sx, fy=k[4] * sy, cx=(k[2] + 0.5) * sx - 0.5,
                   cy=(k[5] + 0.5) * sy - 0.5, width=scan_size, height=scan_size)

    @classmethod
    def d435i_640x480(cls) -> CameraIntrinsics:
        """Nominal RealSense D435i colour intrinsics at 640x480 (``d435i_k``), scaled."""
        return cls.from_camera_info(d435i_k(), D435I_WIDTH, D435I_HEIGHT)


@dataclass(frozen=True)
class CameraMounting:
    """Camera pose on the robot: on the centre line, ``forward`` ahead of base_link, ``height``
    above the ground, optical axis pitched ``tilt`` below the horizontal.

    Defaults: a mast on the Husky's front bumper plate (the paper's simulated Husky looks down at
    the rows from about 1 m); with a D435i at 640x480 (43 deg vertical field of view) the image's
    top edge then looks 13.5 deg below the horizon, 4.2 m ahead, so the rows converge near the top.
    """

    height: float = param(1.0, "optical centre above the ground", "m", lo=0.1, hi=5.0)
    tilt: float = param(math.radians(35.0), "camera pitch below the horizontal", "rad",
                        lo=0.0, hi=math.pi / 2, lo_open=True, hi_open=True)
    forward: float = param(0.4, "camera ahead of base_link (the rotation centre)", "m",
                           lo=-2.0, hi=2.0)

    def __post_init__(self):
        check(self)


def _check_speed(v: float, limits: RobotLimits) -> None:
    check_range("v", v, 0.0, limits.max_v)


@dataclass(frozen=True)
class PLawParams:
    """The paper's proportional law (Sec. IV-D): omega = alpha * (w_theta*dtheta + w_offset*dP).

    dtheta is the row's angle to the vertical [rad] and dP = P_r.x - W/2 [px] (RowDetection's
    heading_error_rad and lateral_offset_px, both positive when the row lies to the right).
    ``alpha`` is negative because REP-103's omega turns left when positive: a row to the right
    needs omega < 0.
    """

    v: float = param(FOLLOW_SPEED, "constant forward speed (<= max_v)", "m/s",
                     lo=0.0, hi=HUSKY_MAX_V, tunable=True)
    alpha: float = param(-1.6, "P law gain alpha (REP-103: a row to the right turns right)",
                         "rad/s", hi=0.0, hi_open=True, tunable=True)
    w_theta: float = param(1.0, "P law weight of the heading error dtheta", "1/rad",
                           lo=0.0, tunable=True)
    w_offset: float = param(1.0 / 256, "P law weight of the lateral offset dP "
                                       "(1/256: per half width)", "1/px", lo=0.0,
                            tunable=True)
    limits: RobotLimits = field(default_factory=RobotLimits)

    def __post_init__(self):
        check(self)
        _check_speed(self.v, self.limits)
        if self.w_theta == 0.0 and self.w_offset == 0.0:
            raise ParamError("w_offset", "and w_theta must not both be zero")


@dataclass(frozen=True)
class IbvsParams:
    """Image-based visual servoing on ViSP (Cherubini-Chaumette row features, v imposed).

    Features s = (X, theta): the row line's x at image row ``y_ref`` and its angle, in normalised
    coordinates (vpFeatureLine on the ground plane). The desired line is the image's vertical
    through the principal point (the row under the robot's centre line, parallel to it). omega
    minimises || W (J_v v + J_omega omega + gain * e) ||, W = diag(w_x, w_theta); the linearised
    closed loop then has the real poles -gain and -a*v with a = J_omega^T W J_lat / J_omega^T W
    J_omega [1/m] (about 0.9 /m by default), so both errors converge without oscillation.
    """

    v: float = param(FOLLOW_SPEED, "imposed forward speed (<= max_v)", "m/s",
                     lo=0.0, hi=HUSKY_MAX_V, tunable=True)
    gain: float = param(2.0, "IBVS feature convergence rate lambda", "1/s",
                        lo=0.0, hi=20.0, lo_open=True, tunable=True)
    w_x: float = param(1.0, "IBVS weight of the lateral feature X", "-", lo=0.0,
                       tunable=True)
    w_theta: float = param(0.1, "IBVS weight of the line-angle feature (not both 0)", "-",
                           lo=0.0, tunable=True)
    y_ref: float = param(float(SCAN_SIZE - 1), "scan-space image row of the X feature "
                                               "(P_r's row; <= 4 x the scan height)", "px",
                         lo=0.0, hi=4.0 * SCAN_SIZE)
    camera: CameraIntrinsics = field(default_factory=CameraIntrinsics.d435i_640x480)
    mounting: CameraMounting = field(default_factory=CameraMounting)
    limits: RobotLimits = field(default_factory=RobotLimits)

    def __post_init__(self):
        check(self)
        _check_speed(self.v, self.limits)
        if self.w_x == 0.0 and self.w_theta == 0.0:
            raise ParamError("w_theta", "and w_x must not both be zero")
        check_range("y_ref", self.y_ref, 0.0, 4.0 * self.camera.height)


@dataclass(frozen=True)
class ExitParams:
    """Exit manoeuvre (Sec. IV-E): omega(t) = omega_EOR * exp(-decay * t) (or the heading hold),
    v unchanged, halt after ``distance`` or at T_e, whichever comes first."""

    decay: float = param(0.01, "exit manoeuvre decay lambda (0.01 in the paper)", "1/s",
                         lo=0.0, hi=10.0, tunable=True)
    duration: float = param(20.0, "exit manoeuvre duration T_e until HALTED", "s",
                            lo=0.0, hi=600.0, lo_open=True, tunable=True)
    mode: str = param("line", "exit mode: line = track the row line estimated at the exit's "
                      "start (the last good rows on the ground, placed by odometry) on wheel "
                      "odometry, hold = hold the robot's mean odometry yaw of the last follow "
                      "window (line falls back to it without a usable line estimate), decay = "
                      "the paper's omega_EOR * exp(-decay * t); without fresh odom the paper's "
                      "exit runs", "-", choices=EXIT_MODES)
    heading_gain: float = param(2.0, "line/hold exit: omega = gain * (desired heading - odom "
                                     "yaw)", "1/s",
                                lo=0.0, hi=20.0, lo_open=True, tunable=True)
    hold_max_omega: float = param(0.5, "line/hold exit: |omega| limit", "rad/s", lo=0.0,
                                  hi=HUSKY_MAX_OMEGA, lo_open=True)
    line_distance: float = param(5.0, "line exit on a short row (its rows spanning less than "
                                      "line_bend_min_span, or less than line_curve_span and "
                                      "read straight): the straight row line is fitted to "
                                      "the good rows seen within this distance (odometry) "
                                      "before the exit's start (the last metres before a "
                                      "row's end, its end in view, are the least accurate)",
                                 "m", lo=0.2, hi=50.0, tunable=True)
    line_curve_distance: float = param(12.0, "line exit: the row's bend and its direction at "
                                             "the robot come from a parabola through the good "
                                             "rows seen within this distance (odometry; at "
                                             "least line_distance) before "
                                             "the exit's start: its curvature error falls as "
                                             "the span^-2.5, and its tangent at the robot has "
                                             "no lag (the straight line through line_distance "
                                             "lags a bend and the odometry's yaw drift, which "
                                             "bends a straight row in the odometry frame, by "
                                             "half its length)", "m", lo=0.2, hi=100.0,
                                        tunable=True)
    line_curve_span: float = param(6.0, "line exit: a parabola through rows spanning at least "
                                        "this far along the row is trusted alone: its bend "
                                        "(radius up to line_max_radius) without the rows' "
                                        "direction agreeing, else its tangent at the robot; a "
                                        "shorter span bends only where the rows' directions "
                                        "turn with it, else is its tangent where it read a "
                                        "bend and the straight line through line_distance "
                                        "where it read none (over 4.5 m the U-Net's rows bend "
                                        "a straight row's parabola by up to 0.01 1/m in dense "
                                        "rows, 0.02 in sparse ones, over 8-12 m by 0.004)",
                                    "m", lo=0.5, hi=100.0, tunable=True)
    line_bend_min_span: float = param(3.0, "line exit: rows spanning less than this along "
                                           "the row are never bent and their line is the "
                                           "straight one through line_distance (a start "
                                           "mid-row, a short row: over 1.7 m the parabola and "
                                           "the rows' directions bent a straight row to R 19 m; "
                                           "a 25 m bend's sagitta over 1.5 m is 1.1 cm, the "
                                           "U-Net rows' noise)", "m", lo=0.0, hi=100.0,
                                      tunable=True)
    line_segment: float = param(0.5, "line exit: each row's ground segment runs this far beyond "
                                     "its bottom point P_r (the nearest, most accurate part; "
                                     "never beyond the row's measured end)", "m", lo=0.05,
                                hi=10.0, tunable=True)
    line_heading_weight: float = param(1.0, "line exit: the row line's heading is this share "
                                            "of the fitted line's and the rest of the hold's "
                                            "(the robot's mean yaw over the last follow "
                                            "second), about the fitted line's point level with "
                                            "the robot. 1 (default): the rows' direction alone; "
                                            "the hold is the row's direction only when the robot "
                                            "has converged onto it, and a camera that sees the "
                                            "row's end from far starts the exit while the robot "
                                            "still turns onto its row (docs/sim.md, 'Exit "
                                            "heading: the rows, not the robot's yaw'); below 1 "
                                            "it trades the fit's odometry drift over "
                                            "line_distance for the robot's heading error", "-",
                                       lo=0.0, hi=1.0, tunable=True)
    line_lateral_gain: float = param(1.5, "line exit: desired heading error = -atan(gain * "
                                          "cross-track error)", "1/m", lo=0.0, hi=20.0,
                                     tunable=True)
    line_max_correction_deg: float = param(5.0, "line exit: bound of the desired heading error "
                                                "that corrects the cross-track error", "deg",
                                           lo=0.0, hi=45.0, tunable=True)
    line_max_offset: float = param(0.15, "line exit: a fitted line farther than this from the "
                                         "robot at the exit's start is doubtful: hold instead",
                                   "m", lo=0.0, hi=2.0, lo_open=True)
    line_row_jump: float = param(0.1, "line exit: walking back through the good rows' ground "
                                      "segments from the newest, one whose midpoint lies "
                                      "farther than this from the next newer kept one's line "
                                      "belongs to another row (the robot converged onto the "
                                      "neighbouring row, the tracker switched rows) or is a "
                                      "false row: left out of the fit (well under half the "
                                      "narrowest row spacing; consecutive frames of one row "
                                      "lie 1-2 cm apart)", "m", lo=0.0, hi=2.0, lo_open=True)
    line_max_heading_deg: float = param(10.0, "line exit: a fitted line more than this off the "
                                              "robot's yaw at the exit's start is doubtful: hold "
                                              "instead", "deg", lo=0.0, hi=90.0, lo_open=True)
    line_max_radius: float = param(100.0, "line exit: a row fitted with a bend of at most this "
                                          "radius is followed on its bend (the parabola through "
                                          "line_curve_distance) up to the farthest row point "
                                          "seen (the rows' ground segments, or the row's end "
                                          "in the exit's first frame), then straight on its "
                                          "tangent; a larger "
                                          "radius (odometry drift, noise) is taken as "
                                          "straight; 0: never bend",
                                   "m", lo=0.0, hi=10000.0, tunable=True)
    distance: float = param(3.0, "exit manoeuvre distance until HALTED (wheel odometry while "
                                 "fresh, else v*t; 3 m: base_link starts ~1.9 m before the row's "
                                 "end, the Husky (0.99 m long) clears it by ~0.6 m)", "m",
                            lo=0.0, hi=50.0, lo_open=True, tunable=True)
    past_end: float = param(1.0, "exit distance from the row's end on the ground: when the end "
                                 "of row at the exit's start lies on the ground (the filtered "
                                 "end of row on the row line through the camera geometry), the "
                                 "exit drives that far plus this (the default camera: the end "
                                 "reads 1.9-2.1 m ahead, 3 m as `distance`; a camera that sees "
                                 "farther starts the exit farther before the end and drives "
                                 "farther); without a ground end (no end of row read, no "
                                 "camera geometry) `distance`; 0: always `distance`", "m",
                            lo=0.0, hi=20.0, tunable=True)

    def __post_init__(self):
        check(self)


#: headland turn types: U turn (arcs), pivot turn (turn on the spot, skid steer), auto
TURN_TYPES = ("auto", "u", "pivot")


@dataclass(frozen=True)
class TurnParams:
    """Field plan, headland turn into the next row (wheel odometry) and its re-acquisition by
    vision (``control.headland_turn``). Footprint defaults: Clearpath Husky A200."""

    rows: int = param(1, "rows of the field plan: after the last row's exit HALTED, after the "
                         "others a headland turn into the next row (1 = one row, then HALTED)",
                      "rows", lo=1, hi=1000)
    row_step: int = param(1, "rows to the next row at the first turn, signed: + left, - right "
                             "of the travel direction (its sign is the first turn's side)",
                          "rows", lo=-10, hi=10)
    alternate: bool = param(True, "flip row_step's side after each turn (serpentine: left, "
                                  "right, left, ...; false: every turn to the same side)")
    row_spacing: float = param(0.5, "distance between crop-row centre lines", "m", lo=0.1,
                               hi=3.0)
    turn_type: str = param("auto", "auto = a U turn when it fits the headland and min_radius, "
                                   "else a pivot turn; u = arcs only; pivot = turn on the spot, "
                                   "drive across, turn on the spot", "-", choices=TURN_TYPES)
    turn_radius: float = param(0.0, "U-turn radius; 0 = |row_step| * row_spacing / 2 (a "
                                    "semicircle); smaller: arc, straight, arc", "m", lo=0.0,
                               hi=10.0)
    min_radius: float = param(0.2, "smallest arc radius the U turn may use (below it: pivot "
                                   "turn)", "m", lo=0.0, hi=10.0)
    headland_depth: float = param(3.0, "headland depth beyond the row ends: every part of the "
                                       "robot stays within it (minus margin) during the turn; "
                                       "after an exit aborted as a false end of row, counted "
                                       "from the row end that exit measured, also while "
                                       "following on (SAFE_STOP at its edge) and in the next "
                                       "exit", "m", lo=0.5, hi=50.0)
    row_end_ahead: float = param(1.5, "base_link's distance before the row's end when the exit "
                                      "starts (places the row ends for the headland checks; "
                                      "measured in the simulator: 1.58 m with the true mask, "
                                      "1.0-1.4 m with the shipped U-Net, docs/sim.md)", "m",
                                 lo=0.0, hi=10.0)
    row_end_uncertainty: float = param(0.5, "the row ends lie within row_end_ahead +- this: the "
                                            "turn keeps the wheels clear of them as near as "
                                            "row_end_ahead + this and the robot inside the "
                                            "headland as near as row_end_ahead - this", "m",
                                       lo=0.0, hi=5.0)
    margin: float = param(0.1, "safety margin to the headland edge and, for the wheels off the "
                               "row direction, to the row ends", "m", lo=0.0, hi=2.0)
    speed: float = param(0.3, "turn speed on lines and arcs (arcs: at most 0.8 max_omega r)",
                         "m/s", lo=0.0, hi=1.0, lo_open=True)
    pivot_omega: float = param(0.8, "yaw rate of a pivot (turn on the spot)", "rad/s", lo=0.0,
                               hi=2.0, lo_open=True)
    heading_gain: float = param(2.5, "path tracking: omega = v kappa + gain * (desired heading "
                                     "- heading), desired = path heading - atan(lateral_gain "
                                     "* cross-track error)", "1/s", lo=0.0, hi=20.0,
                                lo_open=True)
    lateral_gain: float = param(2.0, "path tracking gain on the cross-track error", "1/m",
                                lo=0.0, hi=20.0)
    timeout: float = param(60.0, "a turn not done after this long -> HALTED", "s", lo=1.0,
                           hi=600.0)
    acquire_speed: float = param(0.25, "ACQUIRING: slow speed into the new row (blind on "
                                       "odometry, then steered by vision)", "m/s", lo=0.0,
                                 hi=1.0, lo_open=True)
    acquire_distance: float = param(3.0, "ACQUIRING: no aligned, consistent row within this "
                                         "distance -> HALTED (says why)", "m", lo=0.1, hi=20.0)
    acquire_max_offset: float = param(0.35, "ACQUIRING: a row is the target row only when its "
                                            "bottom point lies within this share of the half "
                                            "width of the image centre (a neighbour lies about "
                                            "one spacing off)", "-", lo=0.0, hi=1.0,
                                      lo_open=True)
    acquire_max_heading_deg: float = param(15.0, "ACQUIRING: and its angle to the vertical "
                                                 "within this, and the row's heading on the "
                                                 "ground too", "deg", lo=0.0,
                                           hi=60.0, lo_open=True)
    acquire_max_lateral: float = param(0.4, "ACQUIRING: and its line on the ground (the camera "
                                            "geometry) only when it "
                                            "lies within this share of row_spacing of "
                                            "base_link (a neighbour lies one spacing off; the "
                                            "image test acquire_max_offset admitted a row 45 cm "
                                            "off at 13 deg)", "-", lo=0.0, hi=1.0, lo_open=True)
    entry_max_lateral: float = param(0.03, "ACQUIRING -> FOLLOWING once the target row line on "
                                           "the ground (the camera geometry: mounting and "
                                           "intrinsics) lies within this of base_link in each "
                                           "of the last acquire_frames consistent rows; vision "
                                           "steers at acquire_speed until then", "m", lo=0.0,
                                     hi=1.0, lo_open=True)
    entry_max_heading_deg: float = param(2.0, "ACQUIRING -> FOLLOWING: and the target row's "
                                              "heading to the robot within this", "deg",
                                         lo=0.0, hi=45.0, lo_open=True)
    max_odom_error: float = param(0.5, "ACQUIRING: odometry puts the robot more than this "
                                       "share of a row spacing off the target row line -> "
                                       "HALTED (the turn went wrong)", "-", lo=0.0, hi=1.0,
                                  lo_open=True)
    body_length: float = param(0.99, "robot length (footprint, centred on base_link)", "m",
                               lo=0.1, hi=5.0)
    body_width: float = param(0.67, "robot width (footprint)", "m", lo=0.1, hi=5.0)
    track_width: float = param(0.555, "wheel track (centre to centre)", "m", lo=0.1, hi=5.0)
    wheel_base: float = param(0.512, "wheel base (front to rear axle)", "m", lo=0.0, hi=5.0)
    wheel_width: float = param(0.11, "tyre width", "m", lo=0.01, hi=1.0)
    wheel_diameter: float = param(0.33, "tyre diameter", "m", lo=0.05, hi=2.0)

    def __post_init__(self):
        check(self)
        if self.row_step == 0:
            raise ParamError("row_step", "must not be 0 (the next row is at least one over)")
        if self.track_width + self.wheel_width > self.body_width + 0.2:
            raise ParamError("track_width", "plus wheel_width must fit the body width (+0.2 m)")

    def step(self, turn: int) -> int:
        """Signed row step (+ left) of turn number ``turn`` (0 = the first)."""
        return -self.row_step if self.alternate and turn % 2 else self.row_step


@dataclass(frozen=True)
class StateMachineParams:
    """Row-end state machine and watchdog (docs/control.md "Safety behaviour"). The exit band
    belongs to the end-of-row filter (``perception.eor.EorParams``): the machine acts on a row's
    ``eor_detected``. Times are ROS time; a row's age is now - its image stamp."""

    rate_hz: float = param(30.0, "output rate of cmd_vel and row_state (Husky: it stops after "
                                 "0.25 s without a command; a stop comes at most 1/rate after "
                                 "its deadline)", "Hz", lo=10.0, hi=1000.0)
    row_timeout: float = param(0.3, "no fresh CropRow (by image stamp) for longer -> SAFE_STOP",
                               "s", lo=0.0, hi=5.0, lo_open=True)
    follow_timeout: float = param(0.5, "FOLLOWING without a follow twist for longer -> "
                                       "SAFE_STOP (the last one is held up to this age)", "s",
                                  lo=0.0, hi=5.0, lo_open=True)
    invalid_grace: float = param(0.3, "FOLLOWING without a good row (by image stamp) for longer "
                                      "-> SAFE_STOP; the follow twist is held this long", "s",
                                 lo=0.0, hi=10.0)
    max_age: float = param(0.25, "a CropRow whose image stamp is older (or newer) than this on "
                                 "arrival is stale: not a good row, not a fresh CropRow", "s",
                           lo=0.0, hi=5.0, lo_open=True)
    min_confidence: float = param(0.3, "a good row: fresh, valid, not from the scan's fallback "
                                       "anchor (shifts 3) and confidence >= this (measured, "
                                       "docs/control.md)", "-", lo=0.0, hi=1.0, tunable=True)
    end_min_confidence: float = param(0.02, "a shifted row (its end in view, shifts 1-2) scores "
                                            "lower: good down to this confidence within "
                                            "end_approach of the last good full-length row "
                                            "(measured, docs/control.md)", "-", lo=0.0, hi=1.0,
                                      tunable=True)
    end_approach: float = param(5.0, "the longest approach to a row's end: shifted rows count "
                                     "with end_min_confidence up to this long after the last "
                                     "good full-length row (the end enters the image ~4.2 m "
                                     "ahead, the exit starts ~1.9 m ahead: 4.6 s at 0.5 m/s)",
                                "s", lo=0.0, hi=30.0)
    end_gate_px: float = param(40.0, "a camera that sees the row's end from the start: a "
                                     "shifted row also counts with end_min_confidence within "
                                     "end_approach of the last row at min_confidence (any "
                                     "shifts) when its x at the image's middle and bottom rows "
                                     "lies within this of the previous good row's (the same "
                                     "row; scan space)", "px", lo=0.0)
    good_window: float = param(1.0, "window of the good-row share (arrival time)", "s",
                               lo=0.0, hi=10.0, lo_open=True)
    stop_share: float = param(0.5, "good-row share below this -> SAFE_STOP; also needed to "
                                   "acquire and to recover", "-", lo=0.0, hi=1.0, tunable=True)
    full_share: float = param(0.8, "full speed at or above this good-row share, linearly slower "
                                   "down to zero at stop_share (>= stop_share)", "-",
                              lo=0.0, hi=1.0, tunable=True)
    acquire_frames: int = param(3, "consecutive good rows WAITING -> FOLLOWING", "frames", lo=1)
    acquire_turn_deg: float = param(30.0, "WAITING: a good row seen but not confirmed "
                                          "(acquire_frames in a row) turns the robot on the "
                                          "spot (v = 0) towards the row's direction on "
                                          "odometry, at most this far from its yaw at the "
                                          "first good row (0: never; the rows still acquire "
                                          "only by acquire_frames)", "deg", lo=0.0, hi=90.0)
    acquire_turn_omega: float = param(0.3, "the turn-in's |omega| limit", "rad/s", lo=0.0,
                                      hi=HUSKY_MAX_OMEGA, lo_open=True)
    recover_frames: int = param(2, "consecutive good rows SAFE_STOP -> FOLLOWING", "frames",
                                lo=1)
    row_jump_max: float = param(0.2, "FOLLOWING a row (row_jump_after on) and in any "
                                     "SAFE_STOP that would resume FOLLOWING: a row farther "
                                     "from base_link than the last good row by more than this "
                                     "(lateral offsets at base_link) is another row (a "
                                     "neighbour seen through a gap of the followed row), not a "
                                     "good one: the robot stops instead of turning across the "
                                     "crop onto it; a nearer row (the one under the robot) "
                                     "passes. Keep it under half the row spacing (0.5 m rows: "
                                     "0.25 m); 0: off", "m", lo=0.0, hi=5.0)
    row_jump_after: float = param(1.0, "row_jump_max holds from this long after FOLLOWING "
                                       "began (a large start converges onto whichever row is "
                                       "nearest the image centre)", "s", lo=0.0, hi=60.0)
    exit_confirm_frames: int = param(3, "consecutive fresh rows with eor_detected (anchor "
                                        "shifted) to start EXITING (measured, docs/control.md)",
                                     "frames", lo=1)
    end_hold: float = param(1.0, "end-of-row frames (shifts 3 after good rows with the end in "
                                 "view, fewer than abort_frames full rows since) hold the follow "
                                 "twist up to this long after the last good row with the end in "
                                 "view, to confirm the end of row", "s", lo=0.0, hi=5.0)
    abort_frames: int = param(3, "consecutive good full-length rows (shifts 0) while EXITING -> "
                                 "FOLLOWING (a false end of row)", "frames", lo=1)
    abort_past_end: float = param(0.0, "the false-end abort (abort_frames full rows while "
                                       "EXITING) only until the camera's nearest ground (the "
                                       "image's bottom edge) has passed the row's end measured "
                                       "at the exit's start by this (unmeasured end: until "
                                       "base_link has driven turn.row_end_ahead plus this): a "
                                       "gap shorter than the camera's look-ahead shows its rows "
                                       "from the exit's start; rows first seen with the whole "
                                       "view past the end are the headland's (weeds, the next "
                                       "field, a false detection on bare soil): the exit goes on",
                                  "m", lo=0.0, hi=50.0)
    odom_timeout: float = param(0.5, "odometry older than this is not used (exit distance by "
                                     "v*t, no heading hold)", "s", lo=0.0, hi=5.0, lo_open=True)
    eor_omega_window: float = param(
        1.0, "omega_EOR = mean follow omega over this window before the exit (0: the last "
        "command, as the paper; 1 s measured better under detection noise, docs/control.md)",
        "s", lo=0.0, hi=10.0)
    exit: ExitParams = field(default_factory=ExitParams)
    turn: TurnParams = field(default_factory=TurnParams)
    limits: RobotLimits = field(default_factory=RobotLimits)

    def __post_init__(self):
        check(self)
        if self.full_share < self.stop_share:
            raise ParamError("full_share", f"must be >= stop_share ({self.stop_share}), got "
                                           f"{self.full_share}")
