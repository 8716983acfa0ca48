"""row_state_machine_node's camera: the ground checks use the camera_info's intrinsics and the tf
camera mounting (as controller_node does), not the nominal D435i on the default mast."""

import math

import pytest
import rospy

from croprow_ros1.control.headland_turn import row_in_base_link
from croprow_ros1.control.params import CameraIntrinsics, CameraMounting
from croprow_ros1.nodes.row_state_machine import RowStateMachineDriver, RowStateMachineParams
from croprow_ros1.perception.detection import RowDetection

# a row line 60 px right of the scan's centre at the bottom, leaning to the left
ROW = RowDetection.from_points(250.0, 0.0, 316.0, 511.0, confidence=0.8)
# a 848x480 wide camera (D435i colour at 848x480) and a 320x240 one with a long lens
WIDE_K = [421.0, 0.0, 423.5, 0.0, 421.0, 239.5, 0.0, 0.0, 1.0]
TELE_K = [600.0, 0.0, 159.5, 0.0, 600.0, 119.5, 0.0, 0.0, 1.0]


def ground(driver):
    m = driver.machine
    return row_in_base_link(ROW, m.camera, m.mounting)


def test_camera_info_sets_the_intrinsics_of_the_ground_checks():
    d = RowStateMachineDriver(RowStateMachineParams())
    nominal = ground(d)
    assert d.machine.camera == CameraIntrinsics.d435i_640x480()
    assert d.set_camera_info(TELE_K, 320, 240) is True
    assert d.machine.camera == CameraIntrinsics.from_camera_info(TELE_K, 320, 240)
    assert d.set_camera_info(TELE_K, 320, 240) is False       # the same camera: no change
    tele = ground(d)
    d.set_camera_info(WIDE_K, 848, 480)
    wide = ground(d)
    # the same scan-space line is another line on the ground under another lens: with the
    # nominal intrinsics the acquisition and entry tests would judge another line
    assert abs(wide[0] - nominal[0]) > 0.03
    assert abs(math.degrees(tele[1] - nominal[1])) > 1.0


def test_unusable_camera_info_keeps_the_previous_intrinsics():
    d = RowStateMachineDriver(RowStateMachineParams())
    d.set_camera_info(TELE_K, 320, 240)
    with pytest.raises(ValueError):
        d.set_camera_info([0.0] * 9, 320, 240)
    with pytest.raises(ValueError):
        d.set_camera_info(TELE_K[:8], 320, 240)
    assert d.machine.camera == CameraIntrinsics.from_camera_info(TELE_K, 320, 240)


def test_tf_mounting_is_used_and_survives_live_tuning():
    params = RowStateMachineParams()
    d = RowStateMachineDriver(params)
    assert d.machine.mounting == params.mounting()
    low = CameraMounting(height=0.7, tilt=math.radians(45.0), forward=0.3)
    before = ground(d)
    d.set_mounting(low)
    assert d.machine.mounting == low
    assert ground(d) != pytest.approx(before, abs=1e-3)
    d.set_params(RowStateMachineParams(min_confidence=0.4))   # a dynamic_reconfigure update
    assert d.machine.mounting == low and d.machine.params.min_confidence == 0.4


def test_without_tf_live_tuning_takes_the_camera_parameters():
    d = RowStateMachineDriver(RowStateMachineParams())
    d.set_params(RowStateMachineParams(camera_height=1.2, camera_tilt_deg=30.0))
    assert d.machine.mounting.height == 1.2
    assert math.degrees(d.machine.mounting.tilt) == pytest.approx(30.0)


def _info(k, width, height):
    from sensor_msgs.msg import CameraInfo

    return CameraInfo(K=k, width=width, height=height)


@pytest.mark.parametrize('core_of', ['state_machine', 'controller'])
def test_apply_camera_info_sets_good_and_keeps_the_last_on_bad_messages(core_of, monkeypatch):
    """The one camera_info handler of both nodes: a good message changes the core's intrinsics, an
    unusable one (zero focal length, a 2x2 image, a short K) is logged and leaves them."""
    from croprow_ros1.nodes.camera_pose import apply_camera_info
    from croprow_ros1.nodes.controller import ControllerParams, RowController

    # the throttled warning reads ROS time, as it does in a running node (wall clock here)
    monkeypatch.setattr(rospy.rostime, '_rostime_initialized', True)
    if core_of == 'state_machine':
        core = RowStateMachineDriver(RowStateMachineParams())
        camera = lambda: core.machine.camera  # noqa: E731
    else:
        core = RowController(ControllerParams())
        camera = lambda: core.camera  # noqa: E731
    apply_camera_info('test', _info(TELE_K, 320, 240), core.set_camera_info, camera, 1.0)
    tele = CameraIntrinsics.from_camera_info(TELE_K, 320, 240)
    assert camera() == tele
    for bad in (_info([0.0] * 9, 320, 240), _info(TELE_K[:4], 320, 240)):
        apply_camera_info('test', bad, core.set_camera_info, camera, 1.0)   # must not raise
        assert camera() == tele
