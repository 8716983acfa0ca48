"""ROS-free parts of controller_node: parameters, camera_info scaling, both laws, bad input."""

import math

import croprow_visp_servo  # noqa: F401  (required: CROPROW_REQUIRE_VISP; the IBVS law needs it)
import pytest

from croprow_ros1.control import PaperPController
from croprow_ros1.control.params import d435i_k
from croprow_ros1.nodes.controller import LAWS, ControllerParams, RowController, twist_to_msg
from croprow_ros1.nodes.ros_image import detection_to_msg, msg_to_detection
from croprow_ros1.perception.detection import RowDetection

D435I_K = d435i_k()
ROW_RIGHT = RowDetection.from_points(280.0, 0.0, 330.0, 511.0, confidence=0.6)


def test_node_parameters_build_the_library_parameters():
    from croprow_ros1.control import CameraMounting, IbvsParams, PLawParams, RobotLimits

    p = ControllerParams(v=0.3, max_v=0.6, max_omega=1.5, p_alpha=-2.0, p_w_theta=0.5,
                         p_w_offset=0.01, ibvs_gain=3.0, ibvs_w_x=0.7, ibvs_w_theta=0.2,
                         ibvs_y_ref=400.0, camera_height=1.2, camera_tilt_deg=30.0,
                         camera_forward=0.1)
    limits = RobotLimits(max_v=0.6, max_omega=1.5)
    assert p.law_params('p') == PLawParams(v=0.3, alpha=-2.0, w_theta=0.5, w_offset=0.01,
                                           limits=limits)
    ibvs = p.law_params('ibvs')
    assert ibvs.mounting.tilt == pytest.approx(math.radians(30.0))
    mounting = CameraMounting(height=1.2, tilt=ibvs.mounting.tilt, forward=0.1)
    assert ibvs == IbvsParams(v=0.3, gain=3.0, w_x=0.7, w_theta=0.2, y_ref=400.0,
                              mounting=mounting, limits=limits)


def test_plaw_the_older_name_of_the_p_law_is_read_as_p():
    assert ControllerParams.from_dict({'law': 'plaw'}).law == 'p'
    assert isinstance(RowController(ControllerParams(law='plaw')).controller, PaperPController)


@pytest.mark.parametrize('values, match', [
    ({'law': 'pid'}, '~law must be one of'),
    ({'v': 1.5}, '~v must be finite and in'),
    ({'v': 0.8, 'max_v': 0.5}, r'~v must be finite and in \[0, 0.5\]'),  # cross-field
    ({'v': 'fast'}, '~v must be a number'),
    ({'max_v': 2.0}, '~max_v '),
    ({'max_omega': 0.0}, '~max_omega '),
    ({'p_alpha': 1.0}, '~p_alpha '),
    ({'p_w_offset': -1.0}, '~p_w_offset '),
    ({'p_w_offset': 0.0, 'p_w_theta': 0.0}, '~p_w_offset and w_theta must not both be zero'),
    ({'ibvs_w_x': 0.0, 'ibvs_w_theta': 0.0}, '~ibvs_w_theta and w_x must not both be zero'),
    ({'ibvs_gain': 0.0}, '~ibvs_gain '),
    ({'ibvs_y_ref': 2049.0}, '~ibvs_y_ref '),
    ({'camera_tilt_deg': 90.0}, r'~camera_tilt_deg must be finite and in \(0, 90\)'),
    ({'camera_height': 0.0}, '~camera_height '),
    ({'camera_forward': 2.5}, '~camera_forward '),
    ({'wait_for_camera_info': 1}, '~wait_for_camera_info must be a bool'),
    ({'queue_size': 0}, '~queue_size '),
])
def test_bad_parameters_fail_fast(values, match):
    with pytest.raises(ValueError, match='^' + match):
        ControllerParams.from_dict(values)


def test_p_law_steers_towards_the_row():
    core = RowController(ControllerParams(law='p'))
    twist = core.compute(ROW_RIGHT)
    assert twist.v == 0.5 and twist.omega < 0  # row to the right: turn right (REP-103)
    left = core.compute(RowDetection.from_points(232.0, 0.0, 182.0, 511.0, confidence=0.6))
    assert left.omega == pytest.approx(-twist.omega)


def test_p_law_ignores_camera_info():
    core = RowController(ControllerParams(law='p'))
    assert core.compute(ROW_RIGHT) is not None  # no camera_info needed
    assert core.set_camera_info(D435I_K, 640, 480) and core.camera.fx == pytest.approx(488.0)


def test_invalid_rows_publish_nothing_or_zero():
    det = RowDetection.invalid()
    assert RowController(ControllerParams(law='p')).compute(det) is None
    zero = RowController(ControllerParams(law='p', publish_on_invalid=True)).compute(det)
    assert tuple(zero) == (0.0, 0.0)
    assert RowController(ControllerParams(law='p')).compute(None) is None


def test_nan_fields_never_reach_the_twist():
    msg = detection_to_msg(ROW_RIGHT)
    msg.heading_error_rad = float('nan')
    msg.anchor_x = float('nan')
    det = msg_to_detection(msg)
    for law in LAWS:
        core = RowController(ControllerParams(law=law, wait_for_camera_info=False,
                                              publish_on_invalid=True))
        twist = core.compute(det)
        assert all(math.isfinite(x) for x in twist) and tuple(twist) == (0.0, 0.0)


def test_ibvs_waits_for_camera_info_then_steers():
    core = RowController(ControllerParams())
    assert core.compute(ROW_RIGHT) is None and 'camera_info' in core.last_problem
    assert core.set_camera_info(D435I_K, 640, 480)
    assert not core.set_camera_info(D435I_K, 640, 480)  # unchanged
    cam = core.camera
    assert (cam.fx, cam.fy) == pytest.approx((488.0, 610.0 * 512 / 480))
    assert (cam.cx, cam.cy) == pytest.approx((255.5, 255.5))
    twist = core.compute(ROW_RIGHT)
    assert twist.v == 0.5 and twist.omega < 0 and abs(twist.omega) <= 2.0


def test_ibvs_without_waiting_uses_nominal_intrinsics():
    core = RowController(ControllerParams(wait_for_camera_info=False))
    assert core.compute(ROW_RIGHT).omega < 0


def test_bad_camera_info_is_rejected_and_the_old_one_kept():
    core = RowController(ControllerParams())
    core.set_camera_info(D435I_K, 640, 480)
    before = core.camera
    with pytest.raises(ValueError):
        core.set_camera_info([0.0] * 9, 640, 480)
    with pytest.raises(ValueError):
        core.set_camera_info(D435I_K, 0, 0)
    with pytest.raises(ValueError):
        core.set_camera_info(D435I_K[:4], 640, 480)
    assert core.camera == before and core.compute(ROW_RIGHT) is not None


def test_implausible_camera_info_does_not_flip_the_steering():
    """A 2x2 camera_info with a 640x480 K once turned omega from -0.02 to +0.81; K entries of 1e-9
    raised inside ViSP. Both are rejected and the steering keeps its sign."""
    core = RowController(ControllerParams())
    core.set_camera_info(D435I_K, 640, 480)
    good = core.compute(ROW_RIGHT).omega
    for k, w, h in ((D435I_K, 2, 2), ([1e-9, 0, 319.5, 0, 1e-9, 239.5, 0, 0, 1], 640, 480)):
        with pytest.raises(ValueError):
            core.set_camera_info(k, w, h)
        assert core.compute(ROW_RIGHT).omega == pytest.approx(good)
    assert good < 0


def test_omega_is_clamped_to_the_limits():
    core = RowController(ControllerParams(law='p', p_alpha=-100.0, max_omega=0.5))
    assert core.compute(ROW_RIGHT).omega == pytest.approx(-0.5)


def test_twist_to_msg():
    msg = twist_to_msg(RowController(ControllerParams(law='p')).compute(ROW_RIGHT))
    assert msg.linear.x == 0.5 and msg.angular.z < 0 and msg.linear.y == 0 and msg.angular.x == 0
