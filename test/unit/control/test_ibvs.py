"""The ViSP IBVS (C++ module croprow_visp_servo) against an independent numpy model.

Fails instead of skipping when CROPROW_REQUIRE_VISP=1 (the catkin test command sets it).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from croprow_ros1.control import CameraMounting, IbvsParams
from croprow_ros1.control import geometry as g
from croprow_ros1.control.params import CameraIntrinsics
from croprow_ros1.perception.detection import RowDetection


@pytest.fixture(scope="module")
def ctrl(visp):
    from croprow_ros1.control.ibvs import IbvsController
    return IbvsController(IbvsParams())


MOUNT = CameraMounting()
CAM = CameraIntrinsics.d435i_640x480()
Y_REF = (511.0 - CAM.cy) / CAM.fy


def _line(pose):
    ax, ay, bx, by = g.row_line_pixels(pose, 0.0, MOUNT, CAM, 0.0, 511.0)
    return g.line_from_points(*g.pixel_to_normalised(ax, ay, CAM),
                              *g.pixel_to_normalised(bx, by, CAM))


def _features(pose):
    return g.row_features(*_line(pose), Y_REF)


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (0.0, 0.1, 0.1), (1.0, -0.15, -0.25),
                                  (0.0, 0.2, 0.35)])
def test_numpy_jacobian_matches_finite_differences(pose):
    """Cherubini-Chaumette interaction matrix (numpy) vs. moving the robot in the simulator."""
    s = _features(pose)
    rho, theta = _line(pose)
    J = g.row_jacobians(rho, theta, Y_REF, MOUNT)
    x, y, yaw = pose
    h = 1e-6
    c, sn = math.cos(yaw), math.sin(yaw)
    fd = np.column_stack([(_features((x + h * c, y + h * sn, yaw)) - s) / h,
                          (_features((x - h * sn, y + h * c, yaw)) - s) / h,
                          (_features((x, y, yaw + h)) - s) / h])
    np.testing.assert_allclose(J, fd, atol=1e-5)


def test_visp_matrices_match_numpy(visp, ctrl):
    impl = ctrl._impl
    np.testing.assert_allclose(np.array(impl.twist_matrix()),
                               g.velocity_twist(g.c_M_e(MOUNT)), atol=1e-12)
    plane = g.ground_plane(MOUNT)
    for rho, theta in [(0.0, 0.0), (0.1, 0.2), (-0.3, -0.4), (0.5, 0.9)]:
        np.testing.assert_allclose(np.array(impl.line_interaction(rho, theta)),
                                   g.line_interaction(rho, theta, plane), atol=1e-12)
        # ViSP's line + chain rule vs. the numpy sliding-point derivation
        np.testing.assert_allclose(np.array(impl.jacobian(rho, theta)),
                                   g.row_jacobians(rho, theta, Y_REF, MOUNT), atol=1e-12)


def test_omega_matches_the_numpy_law(visp, ctrl):
    p = ctrl.params
    for pts in [(300.0, 0.0, 280.0, 511.0), (200.0, 100.0, 150.0, 511.0),
                (256.0, 0.0, 300.0, 511.0)]:
        cmd = ctrl.compute_points(*pts)
        x1, y1 = g.pixel_to_normalised(*pts[:2], CAM)
        x2, y2 = g.pixel_to_normalised(*pts[2:], CAM)
        rho, theta = g.line_from_points(x1, y1, x2, y2)
        ref = g.ibvs_omega(rho, theta, Y_REF, p.v, p.gain, p.w_x, p.w_theta, MOUNT)
        assert cmd.v == p.v
        assert cmd.omega == pytest.approx(max(-2.0, min(2.0, ref)), abs=1e-9)
        assert ctrl.diagnostics["valid"]


def test_desired_row_gives_zero_omega_and_signs(ctrl):
    centre = CAM.cx
    assert ctrl.compute_points(centre, 0.0, centre, 511.0).omega == pytest.approx(0.0, abs=1e-12)
    # row parallel but to the robot's right (robot left of it): turn right
    right = g.row_line_pixels((0.0, 0.15, 0.0), 0.0, MOUNT, CAM, 0.0, 511.0)
    assert ctrl.compute_points(*right).omega < 0
    left = g.row_line_pixels((0.0, -0.15, 0.0), 0.0, MOUNT, CAM, 0.0, 511.0)
    assert ctrl.compute_points(*left).omega > 0


def test_lateral_rate_is_positive_and_predicts_the_pole(ctrl):
    a = ctrl.nominal_lateral_rate
    assert a == pytest.approx(g.lateral_rate(g.row_jacobians(0, 0, Y_REF, MOUNT), 1.0, 0.1))
    # X alone: a = 1 / (distance to the ground point seen at y_ref)
    assert 1.0 / g.ground_distance_of_row(511.0, MOUNT, CAM) == pytest.approx(
        g.lateral_rate(g.row_jacobians(0, 0, Y_REF, MOUNT), 1.0, 0.0))
    assert 0.5 < a < 1.5


def test_weights_that_cannot_converge_are_rejected(visp):
    from croprow_ros1.control.ibvs import IbvsController
    with pytest.raises(ValueError):
        IbvsController(IbvsParams(w_x=0.0, w_theta=1.0))  # theta alone: a < 0, offset diverges


def test_camera_update(ctrl):
    from croprow_ros1.control.ibvs import IbvsController
    c = IbvsController(IbvsParams())
    before = c.compute_points(300.0, 0.0, 280.0, 511.0).omega
    c.set_camera(CameraIntrinsics.from_camera_info([900, 0, 639.5, 0, 900, 359.5, 0, 0, 1],
                                                   1280, 720))
    assert c.params.camera.fx == pytest.approx(360.0)
    assert c.compute_points(300.0, 0.0, 280.0, 511.0).omega != pytest.approx(before)


@pytest.mark.parametrize("pts", [(math.nan, 0, 1, 511), (1, 0, math.inf, 511),
                                 (100, 100, 100, 100), (0, 300, 511, 300), (1e300, 0, 0, 511)])
def test_degenerate_input_gives_zero(ctrl, pts):
    assert tuple(ctrl.compute_points(*pts)) == (0.0, 0.0)
    assert not ctrl.diagnostics["valid"] and ctrl.diagnostics["reason"]


def test_invalid_detection_gives_zero(ctrl):
    assert tuple(ctrl.compute(RowDetection.invalid())) == (0.0, 0.0)
    assert tuple(ctrl.compute(None)) == (0.0, 0.0)


@settings(max_examples=300, deadline=None)
@given(st.tuples(*[st.floats(allow_nan=True, allow_infinity=True)] * 4))
def test_any_input_gives_a_finite_bounded_twist(ctrl, pts):
    v, omega = ctrl.compute_points(*pts)
    assert math.isfinite(v) and math.isfinite(omega)
    assert abs(v) <= 1.0 and abs(omega) <= 2.0


def test_cpp_rejects_bad_parameters(visp):
    from croprow_ros1.control.ibvs import to_cpp_params

    visp.IbvsRowController(to_cpp_params(IbvsParams(), visp))  # the Python defaults are valid
    p = to_cpp_params(IbvsParams(), visp)
    p.tilt = 2.0
    with pytest.raises(ValueError):
        visp.IbvsRowController(p)
    with pytest.raises(ValueError):  # no C++ defaults: a field left unset is rejected
        visp.IbvsRowController(visp.IbvsParams())
    assert visp.VISP_VERSION.startswith("3.")
