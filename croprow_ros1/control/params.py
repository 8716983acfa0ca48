"""Typed, validated parameters of the controllers, the exit manoeuvre and the row-end state machine.

Every dataclass validates itself on construction and raises ``ValueError`` on a bad value (fail
fast: a mistyped launch-file parameter must not reach the wheels). Units are in the comments.
Sign conventions follow ROS REP-103: base_link x forward, y left, z up; a positive angular velocity
turns the robot to the left (counter-clockwise seen from above).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from .. import SCAN_SIZE

#: clearpath husky_velocity_controller caps (SPEC "Husky facts").
HUSKY_MAX_V = 1.0       # [m/s]
HUSKY_MAX_OMEGA = 2.0   # [rad/s]


def _finite(name: str, value: float) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def _check_range(name: str, value: float, lo: float | None = None, hi: float | None = None,
                 lo_open: bool = False, hi_open: bool = False) -> None:
    value = _finite(name, value)
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise ValueError(f"{name} must be {'>' if lo_open else '>='} {lo}, got {value}")
    if hi is not None and (value > hi or (hi_open and value == hi)):
        raise ValueError(f"{name} must be {'<' if hi_open else '<='} {hi}, got {value}")


@dataclass(frozen=True)
class RobotLimits:
    """Velocity limits every output twist is clamped to (defaults: the Husky's controller caps)."""

    max_v: float = HUSKY_MAX_V          # [m/s] |v| limit, (0, 1.0]
    max_omega: float = HUSKY_MAX_OMEGA  # [rad/s] |omega| limit, (0, 2.0]

    def __post_init__(self):
        _check_range("max_v", self.max_v, 0.0, HUSKY_MAX_V, lo_open=True)
        _check_range("max_omega", self.max_omega, 0.0, HUSKY_MAX_OMEGA, lo_open=True)


#: Plausible camera_info: the smallest image side, the field-of-view range and the largest
#: fx/fy ratio a real pinhole camera (lens distortion aside) can have.
MIN_CAMERA_SIDE = 32        # [px]
FOV_RANGE_DEG = (5.0, 170.0)  # [deg] horizontal and vertical
MAX_PIXEL_ASPECT = 2.0      # [-] max(fx/fy, fy/fx)


def check_camera_info(k, width: int, height: int) -> None:
    """Raise ValueError unless the row-major ``K`` and the image size describe a plausible camera:
    finite, K = [fx 0 cx; 0 fy cy; 0 0 1] with fx, fy > 0, both sides >= MIN_CAMERA_SIDE, the
    principal point inside the image, horizontal and vertical fields of view in FOV_RANGE_DEG
    and square-ish pixels. A 2x2 camera_info with a 640x480 K, or K entries of 1e-9, would
    otherwise steer the robot through nonsense intrinsics."""
    k = [float(x) for x in k]
    if len(k) != 9 or not all(math.isfinite(x) for x in k):
        raise ValueError(f"camera_info K must be 9 finite numbers, got {k}")
    try:
        w, h = int(width), int(height)
    except (TypeError, ValueError):
        raise ValueError(f"camera_info size must be integers, got {width!r}x{height!r}") from None
    if w < MIN_CAMERA_SIDE or h < MIN_CAMERA_SIDE:
        raise ValueError(f"camera_info size {w}x{h} is implausible (min side {MIN_CAMERA_SIDE} px)")
    fx, fy, cx, cy = k[0], k[4], k[2], k[5]
    if not (fx > 0 and fy > 0):
        raise ValueError(f"camera_info K has fx={fx:g}, fy={fy:g}; both must be > 0 "
                         "(an uncalibrated camera publishes zeros)")
    if abs(k[8] - 1.0) > 1e-6 or any(abs(k[i]) > 1e-6 for i in (3, 6, 7)):
        raise ValueError(f"camera_info K is not [fx s cx; 0 fy cy; 0 0 1]: {k}")
    if not (-0.5 <= cx <= w - 0.5 and -0.5 <= cy <= h - 0.5):
        raise ValueError(f"camera_info principal point ({cx:g}, {cy:g}) lies outside the "
                         f"{w}x{h} image: K and the size do not belong together")
    lo, hi = FOV_RANGE_DEG
    for axis, size, f in (("horizontal", w, fx), ("vertical", h, fy)):
        fov = math.degrees(2.0 * math.atan(size / (2.0 * f)))
        if not lo <= fov <= hi:
            raise ValueError(f"camera_info {axis} field of view {fov:.1f} deg (f = {f:g} px for "
                             f"{size} px) is outside [{lo:g}, {hi:g}] deg")
    if max(fx / fy, fy / fx) > MAX_PIXEL_ASPECT:
        raise ValueError(f"camera_info fx/fy = {fx / fy:.3g} is implausible")


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in the scan space (the full image resized to ``width`` x ``height``)."""

    fx: float = 610.0 * SCAN_SIZE / 640  # [px] focal length along x (D435i 640x480: 610 px)
    fy: float = 610.0 * SCAN_SIZE / 480  # [px] focal length along y
    cx: float = (SCAN_SIZE - 1) / 2.0    # [px] principal point x
    cy: float = (SCAN_SIZE - 1) / 2.0    # [px] principal point y
    width: int = SCAN_SIZE   # [px]
    height: int = SCAN_SIZE  # [px]

    def __post_init__(self):
        for name in ("fx", "fy"):
            _check_range(name, getattr(self, name), 0.0, lo_open=True)
        for name in ("cx", "cy"):
            _finite(name, getattr(self, name))
        if int(self.width) < 2 or int(self.height) < 2:
            raise ValueError(f"image size must be >= 2x2, got {self.width}x{self.height}")

    @classmethod
    def from_camera_info(cls, k, width: int, height: int, scan_size: int = SCAN_SIZE
                         ) -> CameraIntrinsics:
        """Intrinsics of a ``camera_info`` (row-major 3x3 ``K``, image ``width`` x ``height``)
        scaled to the ``scan_size`` square scan space (the full image resized, as cv2.resize
        does: pixel centres map by u' = (u + 0.5) * s - 0.5)."""
        k = [float(x) for x in k]
        if len(k) != 9:
            raise ValueError(f"K must have 9 elements, got {len(k)}")
        check_camera_info(k, width, height)
        sx, sy = scan_size / float(width), scan_size / float(height)
        return cls(fx=k[0] * sx, fy=k[4] * sy, cx=(k[2] + 0.5) * sx - 0.5,
                   cy=(k[5] + 0.5) * sy - 0.5, width=scan_size, height=scan_size)

    @classmethod
    def d435i_640x480(cls) -> CameraIntrinsics:
        """Nominal RealSense D435i colour intrinsics at 640x480 (fx = fy = 610 px), scaled."""
        return cls.from_camera_info([610.0, 0, 319.5, 0, 610.0, 239.5, 0, 0, 1], 640, 480)


@dataclass(frozen=True)
class CameraMounting:
    """Camera pose on the robot: on the centre line, ``forward`` ahead of base_link, ``height``
    above the ground, optical axis pitched ``tilt`` below the horizontal.

    Defaults: a mast on the Husky's front bumper plate (the paper's simulated Husky looks down at
    the rows from about 1 m); with a D435i at 640x480 (43 deg vertical field of view) the image's
    top edge then looks 13.5 deg below the horizon, 4.2 m ahead, so the rows converge near the top.
    """

    height: float = 1.0                  # [m] optical centre above the ground, (0.1, 5]
    tilt: float = math.radians(35.0)     # [rad] pitch below the horizontal, (0, pi/2)
    forward: float = 0.4                 # [m] ahead of base_link (rotation centre), [-2, 2]

    def __post_init__(self):
        _check_range("height", self.height, 0.1, 5.0)
        _check_range("tilt", self.tilt, 0.0, math.pi / 2, lo_open=True, hi_open=True)
        _check_range("forward", self.forward, -2.0, 2.0)


@dataclass(frozen=True)
class PLawParams:
    """The paper's proportional law (Sec. IV-D): omega = alpha * (w_theta*dtheta + w_offset*dP).

    dtheta is the row's angle to the vertical [rad] and dP = P_r.x - W/2 [px] (RowDetection's
    theta_rad and offset_px, both positive when the row lies to the right). ``alpha`` is negative
    because REP-103's omega turns left when positive: a row to the right needs omega < 0.
    """

    v: float = 0.5              # [m/s] constant forward speed, [0, max_v]
    alpha: float = -1.6         # [rad/s] proportional gain, < 0
    w_theta: float = 1.0        # [1/rad] weight of the heading error, >= 0
    w_offset: float = 1.0 / 256  # [1/px] weight of the offset error (1/256: per half width), >= 0
    limits: RobotLimits = field(default_factory=RobotLimits)

    def __post_init__(self):
        _check_range("v", self.v, 0.0, self.limits.max_v)
        _check_range("alpha", self.alpha, hi=0.0, hi_open=True)
        _check_range("w_theta", self.w_theta, 0.0)
        _check_range("w_offset", self.w_offset, 0.0)
        if self.w_theta == 0.0 and self.w_offset == 0.0:
            raise ValueError("w_theta and w_offset must not both be zero")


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

    v: float = 0.5             # [m/s] imposed forward speed, [0, max_v]
    gain: float = 2.0          # [1/s] feature error convergence rate lambda, (0, 20]
    w_x: float = 1.0           # [-] weight of the X (lateral image position) error, >= 0
    w_theta: float = 0.1       # [-] weight of the theta (line angle) error, >= 0
    y_ref: float = float(SCAN_SIZE - 1)  # [px] scan-space row of the X feature (P_r's row)
    camera: CameraIntrinsics = field(default_factory=CameraIntrinsics.d435i_640x480)
    mounting: CameraMounting = field(default_factory=CameraMounting)
    limits: RobotLimits = field(default_factory=RobotLimits)

    def __post_init__(self):
        _check_range("v", self.v, 0.0, self.limits.max_v)
        _check_range("gain", self.gain, 0.0, 20.0, lo_open=True)
        _check_range("w_x", self.w_x, 0.0)
        _check_range("w_theta", self.w_theta, 0.0)
        if self.w_x == 0.0 and self.w_theta == 0.0:
            raise ValueError("w_x and w_theta must not both be zero")
        _check_range("y_ref", self.y_ref, 0.0, 4.0 * self.camera.height)

    def with_camera(self, camera: CameraIntrinsics) -> IbvsParams:
        """The same parameters with the intrinsics of a new ``camera_info``."""
        return replace(self, camera=camera)


@dataclass(frozen=True)
class ExitParams:
    """Exit manoeuvre (Sec. IV-E): omega(t) = omega_EOR * exp(-decay * t), v unchanged, halt at
    T_e or after ``distance`` metres, whichever comes first."""

    decay: float = 0.01        # [1/s] lambda of the exponential decay, [0, 10]
    duration: float = 20.0     # [s] T_e, time from the exit's start to the halt, (0, 600]
    distance: float = 3.0      # [m] path length from the exit's start to the halt (wheel odometry
    #                            when fresh, else v*t), (0, 50]; 3 m: base_link starts ~1.9 m
    #                            before the row's end, so the Husky (0.99 m) clears it by ~0.6 m

    def __post_init__(self):
        _check_range("decay", self.decay, 0.0, 10.0)
        _check_range("duration", self.duration, 0.0, 600.0, lo_open=True)
        _check_range("distance", self.distance, 0.0, 50.0, lo_open=True)


@dataclass(frozen=True)
class StateMachineParams:
    """Row-end state machine and watchdog (docs/control.md, "Safety behaviour")."""

    rate_hz: float = 30.0          # [Hz] output rate of the command, [10, 1000] (Husky: 0.25 s
    #                                timeout; a stop comes at most 1/rate after its deadline)
    row_timeout: float = 0.3       # [s] no fresh CropRow (by image stamp) for longer -> SAFE_STOP, (0, 5]
    follow_timeout: float = 0.5    # [s] no follow twist for longer -> SAFE_STOP (external follow
    #                                only: on_follow; the last one is held up to this age), (0, 5]
    invalid_grace: float = 0.3     # [s] no good row (by image stamp) for longer -> SAFE_STOP (while
    #                                FOLLOWING; the follow twist is held this long), [0, 10]
    max_age: float = 0.25          # [s] a row whose image stamp is older (or newer) than this on
    #                                arrival is stale: not a good row, not a fresh CropRow, (0, 5]
    min_confidence: float = 0.1    # [-] a good row: valid, fresh, not the fallback anchor and
    #                                confidence >= this, [0, 1] (measured, docs/control.md)
    good_window: float = 1.0       # [s] window of the good-row share (arrival time), (0, 10]
    stop_share: float = 0.5        # [-] good-row share below this -> SAFE_STOP; also needed to
    #                                acquire and to recover, [0, 1]
    full_share: float = 0.8        # [-] full speed at or above this share, linearly slower down to
    #                                zero at stop_share, [stop_share, 1]
    acquire_frames: int = 3        # [frames] consecutive good rows to start FOLLOWING, >= 1
    recover_frames: int = 2        # [frames] consecutive good rows to leave SAFE_STOP, >= 1
    eor_band: tuple[float, float] = (0.4 * SCAN_SIZE, 0.6 * SCAN_SIZE)  # [px] [2h, 3h], h = 0.2*512
    exit_confirm_frames: int = 3   # [frames] consecutive fresh in-band filtered EORs to start
    #                                EXITING (measured, docs/control.md), >= 1
    end_hold: float = 1.0          # [s] end-of-row frames (shifts 3 right after good rows with the
    #                                end in view) hold the follow twist up to this long after the
    #                                last good row, to confirm the end of row, [0, 5]
    abort_frames: int = 3          # [frames] consecutive good full-length rows (shifts 0)
    #                                while EXITING -> back to FOLLOWING (a false end of row), >= 1
    odom_timeout: float = 0.5      # [s] odometry older than this: the exit distance is v*t, (0, 5]
    eor_omega_window: float = 1.0  # [s] omega_EOR = mean follow omega over this window, [0, 10]
    #                                (0: the last follow command, as the paper; 1 s measured
    #                                better under detection noise, docs/control.md)
    exit: ExitParams = field(default_factory=ExitParams)
    limits: RobotLimits = field(default_factory=RobotLimits)

    def __post_init__(self):
        _check_range("rate_hz", self.rate_hz, 10.0, 1000.0)
        _check_range("row_timeout", self.row_timeout, 0.0, 5.0, lo_open=True)
        _check_range("follow_timeout", self.follow_timeout, 0.0, 5.0, lo_open=True)
        _check_range("invalid_grace", self.invalid_grace, 0.0, 10.0)
        _check_range("max_age", self.max_age, 0.0, 5.0, lo_open=True)
        _check_range("min_confidence", self.min_confidence, 0.0, 1.0)
        _check_range("good_window", self.good_window, 0.0, 10.0, lo_open=True)
        _check_range("stop_share", self.stop_share, 0.0, 1.0)
        _check_range("full_share", self.full_share, self.stop_share, 1.0)
        _check_range("odom_timeout", self.odom_timeout, 0.0, 5.0, lo_open=True)
        _check_range("end_hold", self.end_hold, 0.0, 5.0)
        _check_range("eor_omega_window", self.eor_omega_window, 0.0, 10.0)
        for name in ("acquire_frames", "recover_frames", "exit_confirm_frames", "abort_frames"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if len(self.eor_band) != 2:
            raise ValueError(f"eor_band must be (low, high), got {self.eor_band!r}")
        lo, hi = (_finite("eor_band", b) for b in self.eor_band)
        if not 0.0 <= lo < hi:
            raise ValueError(f"eor_band must satisfy 0 <= low < high, got {self.eor_band!r}")
