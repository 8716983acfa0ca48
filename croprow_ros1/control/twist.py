"""The command type every controller and the state machine return, and its safety clamp."""

from __future__ import annotations

import math
from typing import NamedTuple

from .params import RobotLimits


class Twist(NamedTuple):
    """Planar twist of base_link (REP-103): forward speed ``v`` [m/s], yaw rate ``omega`` [rad/s]."""

    v: float = 0.0
    omega: float = 0.0


ZERO = Twist(0.0, 0.0)


def _clip(x: float, limit: float) -> float:
    """``x`` (finite, checked by the caller) within +-``limit``."""
    return max(-limit, min(limit, float(x)))


def safe_twist(v: float, omega: float, limits: RobotLimits) -> Twist:
    """Finite twist within ``limits``: finite components are clipped to the limits; a NaN, an
    infinity or a non-number in either component zeroes the whole twist (a command with an
    undefined half is not trusted at all)."""
    try:
        ok = math.isfinite(float(v)) and math.isfinite(float(omega))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        return ZERO
    return Twist(_clip(v, limits.max_v), _clip(omega, limits.max_omega))
