"""Unicycle kinematics of the skid-steer Husky: one step of a constant twist, integrated exactly.

Used by both simulators (``sim.geometric_loop``, the ideal-detection loop, and ``sim.robot``, the
rendered field's robot) so that they move the robot the same way.
"""

from __future__ import annotations

import math


def arc_step(pose, v: float, omega: float, dt: float) -> tuple[float, float, float]:
    """Pose (x, y, yaw) [m, m, rad] after ``dt`` s at forward speed ``v`` [m/s] and yaw rate
    ``omega`` [rad/s]: a straight line for omega ~ 0, else an arc of radius v / omega; the
    yaw is wrapped to (-pi, pi]."""
    x, y, yaw = pose
    if abs(omega) < 1e-9:
        return x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw), yaw
    r = v / omega
    yaw2 = yaw + omega * dt
    return (x + r * (math.sin(yaw2) - math.sin(yaw)), y - r * (math.cos(yaw2) - math.cos(yaw)),
            math.atan2(math.sin(yaw2), math.cos(yaw2)))
