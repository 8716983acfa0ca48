"""Acquisition turn-in: WAITING, a row seen but not confirmed, the robot turns on the spot
towards its direction on wheel odometry.

A camera that sees past the row's end, the row at a large start heading leaving the image side,
finds the row in one frame and loses it in the next; parallel to it, the row lies in view
(docs/sim.md "Trials that never ran"). The turn is bounded: at most ``acquire_turn_deg`` from the
odometry yaw at the first good row, whatever the rows say. Pure Python; the state machine decides
when it may turn (fresh rows and odometry, the last row not good, a good one recently).
"""

from __future__ import annotations

import math

from .exit import wrap
from .params import RobotLimits
from .twist import ZERO, Twist, safe_twist

#: a turn on the spot (WAITING's turn-in, ACQUIRING's turn onto the rows) stops this close to
#: the rows' direction [deg]
TURN_IN_TOLERANCE_DEG = 1.0


class AcquisitionTurnIn:
    """The odometry yaws [rad] of the turn-in: ``origin`` at the first good row, ``target``
    the yaw that lays the robot parallel to the newest good row (None: no turn)."""

    def __init__(self) -> None:
        self.forget()

    def forget(self) -> None:
        """No turn-in (a new WAITING, or odometry that cannot relate the yaws)."""
        self.origin: float | None = None
        self.target: float | None = None

    def end(self) -> None:
        """WAITING ended: the target is dropped; the origin stays, so that ``acquire_turn_deg``
        bounds every turn-in until ``forget`` (back from SAFE_STOP a new good row aims again)."""
        self.target = None

    def aim(self, yaw: float, row_yaw: float, limit: float) -> None:
        """A good row at ``row_yaw`` [rad] in base_link (its line on the ground), the robot at
        odometry ``yaw``: the target lays the robot parallel to it, at most ``limit`` [rad] from
        the origin (the yaw at the first good row)."""
        if self.origin is None:
            self.origin = yaw
        off = wrap(yaw + row_yaw - self.origin)
        self.target = self.origin + max(-limit, min(limit, off))

    def rebase(self, yaw: float, prev_yaw: float, dt: float, odom_timeout: float,
               max_omega: float) -> None:
        """A new odometry ``yaw``, ``dt`` [s] after the previous fresh one (``prev_yaw``): an
        odometry yaw jump (a reset of the odom frame: more than ``max_omega`` could turn in
        ``dt``, plus 0.05 rad) moves both yaws with it, so that the limit bounds the robot's real
        turn; after stale odometry (the turn stopped, the frames cannot be related) the turn-in
        is forgotten."""
        if self.origin is None:
            return
        if not dt <= odom_timeout:
            self.forget()
            return
        step = wrap(yaw - prev_yaw)
        if abs(step) > max_omega * dt + 0.05:
            self.origin += step
            if self.target is not None:
                self.target += step

    def command(self, yaw: float, gain: float, max_omega: float, limits: RobotLimits) -> Twist:
        """The turn on the spot (v = 0) towards the target at ``gain`` x the yaw error, at most
        ``max_omega`` [rad/s]; zero without a target or within TURN_IN_TOLERANCE_DEG of it."""
        if self.target is None:
            return ZERO
        err = wrap(self.target - yaw)
        if abs(err) <= math.radians(TURN_IN_TOLERANCE_DEG):
            return ZERO
        return turn_on_the_spot(err, gain, max_omega, limits)


def turn_on_the_spot(err: float, gain: float, max_omega: float, limits: RobotLimits) -> Twist:
    """v = 0, omega = ``gain`` x the yaw error ``err`` [rad], at most ``max_omega`` [rad/s]:
    the turn-in of WAITING and ACQUIRING's turn onto the rows."""
    omega = max(-max_omega, min(max_omega, gain * err))
    return safe_twist(0.0, omega, limits)
