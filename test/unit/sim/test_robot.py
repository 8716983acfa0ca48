"""Husky unicycle: latency, velocity and acceleration limits, noise, odometry drift."""

import math

import pytest

from croprow_ros1.sim.robot import Robot
from croprow_ros1.sim.scenario import RobotConfig

EXACT = RobotConfig(odom_v_scale=0.0, odom_omega_scale=0.0, odom_omega_bias=0.0, odom_noise=0.0,
                    max_accel=20.0, max_alpha=50.0, latency=0.0)


def test_straight_line_exact():
    r = Robot((0.0, 0.0, 0.0), EXACT)
    r.command(0.5, 0.0)
    for _ in range(20):
        r.step(0.1)
    assert r.pose[0] == pytest.approx(1.0, abs=0.01) and abs(r.pose[1]) < 1e-9
    assert r.odom[0] == pytest.approx(r.pose[0], abs=1e-9)


def test_latency_delays_the_command():
    cfg = RobotConfig(latency=0.2, max_accel=20.0)
    r = Robot((0.0, 0.0, 0.0), cfg)
    r.command(0.5, 0.0, t=0.0)
    r.step(0.15)
    assert r.pose[0] == 0.0
    r.step(0.35)
    assert r.pose[0] > 0.1


def test_limits_clamp_speed_and_acceleration():
    r = Robot((0.0, 0.0, 0.0), RobotConfig(latency=0.0, max_accel=1.0))
    r.command(5.0, 9.0)
    r.step(0.1)
    assert r.v == pytest.approx(0.1, abs=1e-6)  # 1 m/s^2 for 0.1 s
    for _ in range(30):
        r.step(0.1)
    assert r.v == pytest.approx(1.0) and r.omega == pytest.approx(2.0)


def test_nan_command_is_zero():
    r = Robot((0.0, 0.0, 0.0), EXACT)
    r.command(math.nan, 0.3)
    r.step(0.5)
    assert r.pose == (0.0, 0.0, 0.0) and r.stopped


def test_odometry_drifts_with_bias_but_truth_does_not():
    cfg = RobotConfig(latency=0.0, odom_omega_bias=0.01, odom_noise=0.0, omega_noise=0.0)
    r = Robot((0.0, 0.0, 0.0), cfg)
    r.command(0.5, 0.0)
    for _ in range(100):
        r.step(0.1)
    assert abs(r.pose[2]) < 1e-9
    assert r.odom[2] == pytest.approx(0.1, rel=0.05)  # 0.01 rad/s for 10 s


def test_actuation_noise_moves_heading():
    r = Robot((0.0, 0.0, 0.0), RobotConfig(latency=0.0, omega_noise=0.2), seed=1)
    r.command(0.5, 0.0)
    for _ in range(50):
        r.step(0.1)
    assert abs(r.pose[2]) > 1e-3
