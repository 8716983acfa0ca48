import math

import pytest

from croprow_ros1.control.kinematics import arc_step


def test_a_quarter_circle_ends_a_radius_ahead_and_to_the_left():
    # v = 0.5 m/s, omega = 0.5 rad/s: radius 1 m; pi s turn a quarter circle to the left
    x, y, yaw = arc_step((0.0, 0.0, 0.0), 0.5, 0.5, math.pi)
    assert (x, y, yaw) == pytest.approx((1.0, 1.0, math.pi / 2), abs=1e-12)


def test_straight_and_split_steps_agree_and_yaw_stays_wrapped():
    assert arc_step((1.0, 2.0, math.pi / 2), 0.4, 0.0, 2.5) == pytest.approx((1.0, 3.0, math.pi / 2))
    one = arc_step((0.0, 0.0, 3.0), 0.5, 0.8, 1.0)
    two = arc_step(arc_step((0.0, 0.0, 3.0), 0.5, 0.8, 0.5), 0.5, 0.8, 0.5)
    assert one == pytest.approx(two, abs=1e-12)
    assert -math.pi < one[2] <= math.pi and one[2] == pytest.approx(3.8 - 2 * math.pi)
