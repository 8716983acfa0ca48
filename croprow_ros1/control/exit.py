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
