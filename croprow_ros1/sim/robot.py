"""Skid-steer Husky as a unicycle: command latency, acceleration and velocity limits, actuation
noise, and wheel odometry with scale errors, a yaw-rate bias and noise (drift)."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..control.kinematics import arc_step
from .scenario import RobotConfig


class Robot:
    """``command(v, omega, t)`` queues a twist that reaches the wheels ``latency`` later;
    ``step(dt)`` advances the true pose and the odometry by ``dt`` (integrated exactly as
    constant-twist arcs on internal steps of at most 10 ms)."""

    def __init__(self, pose, cfg: RobotConfig | None = None, seed: int = 0):
        self.cfg = cfg or RobotConfig()
        self.rng = np.random.default_rng(seed + 104729)
        self.pose = tuple(float(p) for p in pose)       # true (x, y, yaw) [m, m, rad]
        self.odom = (0.0, 0.0, 0.0)                      # odometry frame starts at the start pose
        self.v = self.omega = 0.0                        # actual wheel twist
        self.t = 0.0
        self.distance = 0.0                              # true path length [m]
        self._queue: deque[tuple[float, float, float]] = deque()
        self._cmd = (0.0, 0.0)

    def command(self, v: float, omega: float, t: float | None = None) -> None:
        """A cmd_vel at time ``t`` (default: now); a non-finite component zeroes the twist."""
        v, omega = float(v), float(omega)
        if not (math.isfinite(v) and math.isfinite(omega)):
            v = omega = 0.0  # a twist with an undefined half is not trusted at all
        self._queue.append((self.t if t is None else float(t), v, omega))

    def step(self, dt: float) -> None:
        cfg = self.cfg
        end = self.t + dt
        while self.t < end - 1e-12:
            h = min(0.01, end - self.t)
            while self._queue and self._queue[0][0] + cfg.latency <= self.t + 1e-9:
                _, v, w = self._queue.popleft()
                self._cmd = (max(-cfg.max_v, min(cfg.max_v, v)),
                             max(-cfg.max_omega, min(cfg.max_omega, w)))
            tv, tw = self._cmd
            self.v += max(-cfg.max_accel * h, min(cfg.max_accel * h, tv - self.v))
            self.omega += max(-cfg.max_alpha * h, min(cfg.max_alpha * h, tw - self.omega))
            v, w = self.v, self.omega
            if cfg.v_noise > 0 and v != 0.0:
                v += self.rng.normal(0, cfg.v_noise)
            if cfg.omega_noise > 0 and (v != 0.0 or w != 0.0):
                w += self.rng.normal(0, cfg.omega_noise)
            self.pose = arc_step(self.pose, v, w, h)
            self.distance += abs(v) * h
            # wheel odometry: what the encoders report (scale errors, bias, noise)
            vo = v * (1.0 + cfg.odom_v_scale)
            wo = w * (1.0 + cfg.odom_omega_scale)
            if v != 0.0 or w != 0.0:
                wo += cfg.odom_omega_bias + (self.rng.normal(0, cfg.odom_noise)
                                             if cfg.odom_noise > 0 else 0.0)
            self.odom = arc_step(self.odom, vo, wo, h)
            self.t += h

    @property
    def stopped(self) -> bool:
        return abs(self.v) < 1e-6 and abs(self.omega) < 1e-6

