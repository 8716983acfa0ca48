"""Exit manoeuvre at the row's end (Sec. IV-E)."""

from __future__ import annotations

import math

from .params import ExitParams, RobotLimits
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
