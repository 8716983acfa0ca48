"""The paper's P law and the twist clamp."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from croprow_ros1.control import PaperPController, PLawParams, RobotLimits, safe_twist
from croprow_ros1.perception.detection import RowDetection

any_float = st.floats(allow_nan=True, allow_infinity=True)


def test_law_matches_the_formula():
    p = PLawParams(v=0.4, alpha=-2.0, w_theta=0.7, w_offset=0.01)
    ctrl = PaperPController(p)
    det = RowDetection.from_points(250.0, 0.0, 266.0, 511.0)  # bottom 10 px right of W/2
    cmd = ctrl.compute(det)
    assert cmd.v == 0.4
    assert cmd.omega == pytest.approx(-2.0 * (0.7 * det.heading_error_rad + 0.01 * det.lateral_offset_px))


def test_row_to_the_right_turns_right():
    ctrl = PaperPController()
    assert ctrl.compute(RowDetection.from_points(300.0, 0.0, 330.0, 511.0)).omega < 0
    assert ctrl.compute(RowDetection.from_points(212.0, 0.0, 182.0, 511.0)).omega > 0
    assert ctrl.compute(RowDetection.from_points(256.0, 0.0, 256.0, 511.0)).omega == 0.0


def test_omega_is_clamped_to_the_limits():
    ctrl = PaperPController(PLawParams(alpha=-50.0, limits=RobotLimits(max_omega=1.5)))
    assert ctrl.compute(RowDetection.from_points(0.0, 0.0, 511.0, 511.0)).omega == -1.5


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_rows_give_zero(bad):
    ctrl = PaperPController()
    det = RowDetection.from_points(256.0, 0.0, 256.0, 511.0)
    det.lateral_offset_px = bad
    assert tuple(ctrl.compute(det)) == (0.0, 0.0)
    assert tuple(ctrl.compute(RowDetection.invalid())) == (0.0, 0.0)
    assert tuple(ctrl.compute(None)) == (0.0, 0.0)


@given(theta=any_float, offset=any_float, valid=st.booleans())
def test_any_input_gives_a_finite_bounded_twist(theta, offset, valid):
    p = PLawParams()
    det = RowDetection(valid=valid, anchor_x=1.0, bottom_x=2.0, heading_error_rad=theta,
                       lateral_offset_px=offset)
    v, omega = PaperPController(p).compute(det)
    assert math.isfinite(v) and math.isfinite(omega)
    assert abs(v) <= p.limits.max_v and abs(omega) <= p.limits.max_omega


@given(v=any_float, omega=any_float)
def test_safe_twist_is_finite_and_bounded(v, omega):
    lim = RobotLimits()
    out = safe_twist(v, omega, lim)
    assert math.isfinite(out.v) and math.isfinite(out.omega)
    assert abs(out.v) <= lim.max_v and abs(out.omega) <= lim.max_omega
    if math.isfinite(v) and math.isfinite(omega):
        assert out.v == max(-1.0, min(1.0, v)) and out.omega == max(-2.0, min(2.0, omega))
    else:
        assert tuple(out) == (0.0, 0.0)


@pytest.mark.parametrize('v, omega', [('fast', 0.5), (0.3, 'left'), (None, 0.5), (0.3, [1.0])])
def test_safe_twist_zeroes_a_non_number_in_either_component(v, omega):
    assert tuple(safe_twist(v, omega, RobotLimits())) == (0.0, 0.0)
