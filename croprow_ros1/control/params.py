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

#: clearpath husky_velocity_controller caps (docs/husky.md).
HUSKY_MAX_V = 1.0       # [m/s]
HUSKY_MAX_OMEGA = 2.0   # [rad/s]
#: Default constant forward speed of both steering laws [m/s].
FOLLOW_SPEED = 0.5

#: Nominal RealSense D435i colour camera at 640x480 (docs/husky.md "Camera"): row-major K with
#: fx = fy = 610 px and the principal point at the image centre. Used until a camera_info
#: arrives and by the simulator and the test bags; the real intrinsics come from camera_info.
D435I_WIDTH, D435I_HEIGHT = 640, 480
D435I_FOCAL_PX = 610.0
#: exit manoeuvres: hold the row heading on odometry (default) or the paper's decaying omega
EXIT_MODES = ("hold", "decay")


def d435i_k(width: int = D435I_WIDTH) -> list[float]:
    """Row-major K of the nominal D435i colour camera at ``width`` px (square pixels, focal
    length scaled from 610 px at 640 px, principal point at the centre of a 4:3 image)."""
    f = D435I_FOCAL_PX * width / D435I_WIDTH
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
        if int(width) < 2 or int(height) < 2:
            raise ParamError("camera_info", f"size must be >= 2x2, got {width}x{height}")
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
    theta_rad and offset_px, both positive when the row lies to the right). ``alpha`` is negative
    because REP-103's omega turns left when positive: a row to the right needs omega < 0.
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
    """Exit manoeuvre (Sec. IV-E): omega(t) = omega_EOR * exp(-decay * t), v unchanged, halt at T_e."""

    decay: float = param(0.01, "exit manoeuvre decay lambda (0.01 in the paper)", "1/s",
                         lo=0.0, hi=10.0, tunable=True)
    duration: float = param(20.0, "exit manoeuvre duration T_e until HALTED", "s",
                            lo=0.0, hi=600.0, lo_open=True, tunable=True)
    mode: str = param("hold", "exit mode: hold = hold the row heading on wheel odometry (needs "
                      "odom; without fresh odom the paper's exit runs), decay = the paper's "
                      "omega_EOR * exp(-decay * t)", "-", choices=EXIT_MODES)
    heading_gain: float = param(2.0, "hold exit: omega = gain * (held heading - odom yaw)", "1/s",
                                lo=0.0, hi=20.0, lo_open=True, tunable=True)
    hold_max_omega: float = param(0.5, "hold exit: |omega| limit", "rad/s", lo=0.0,
                                  hi=HUSKY_MAX_OMEGA, lo_open=True)

    def __post_init__(self):
        check(self)


@dataclass(frozen=True)
class StateMachineParams:
    """Row-end state machine and watchdog. The exit band belongs to the end-of-row filter
    (``perception.eor.EorParams``): the machine acts on a row's ``eor_detected``."""

    rate_hz: float = param(20.0, "output rate of cmd_vel and row_state (Husky: it stops after "
                                 "0.25 s without a command)", "Hz", lo=10.0, hi=1000.0)
    row_timeout: float = param(0.3, "no CropRow for longer -> SAFE_STOP", "s",
                               lo=0.0, hi=5.0, lo_open=True)
    follow_timeout: float = param(0.5, "FOLLOWING without a follow twist for longer -> "
                                       "SAFE_STOP (the last one is held up to this age)", "s",
                                  lo=0.0, hi=5.0, lo_open=True)
    invalid_grace: float = param(0.5, "FOLLOWING with only invalid rows for longer -> "
                                      "SAFE_STOP", "s", lo=0.0, hi=10.0)
    min_confidence: float = param(0.0, "a good row: valid and confidence >= this", "-",
                                  lo=0.0, hi=1.0, tunable=True)
    acquire_frames: int = param(3, "consecutive good rows WAITING -> FOLLOWING", "frames", lo=1)
    recover_frames: int = param(2, "consecutive good rows SAFE_STOP -> FOLLOWING", "frames",
                                lo=1)
    exit_confirm_frames: int = param(1, "consecutive rows with eor_detected to start EXITING",
                                     "frames", lo=1)
    eor_omega_window: float = param(
        1.0, "omega_EOR = mean follow omega over this window before the exit (0: the last "
        "command, as the paper; 1 s measured better under detection noise, docs/control.md)",
        "s", lo=0.0, hi=10.0)
    exit: ExitParams = field(default_factory=ExitParams)
    limits: RobotLimits = field(default_factory=RobotLimits)

    def __post_init__(self):
        check(self)
