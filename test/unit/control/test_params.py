"""Parameter validation and camera_info scaling of croprow_ros1.control."""

import math

import pytest

from croprow_ros1.control import (
    CameraIntrinsics,
    CameraMounting,
    ExitParams,
    IbvsParams,
    PLawParams,
    RobotLimits,
    StateMachineParams,
)


@pytest.mark.parametrize("make", [
    lambda: RobotLimits(max_v=0.0),
    lambda: RobotLimits(max_v=1.5),            # above the Husky's cap
    lambda: RobotLimits(max_omega=math.nan),
    lambda: CameraIntrinsics(fx=-1.0),
    lambda: CameraIntrinsics(cx=math.inf),
    lambda: CameraMounting(tilt=0.0),
    lambda: CameraMounting(tilt=math.pi / 2),
    lambda: CameraMounting(height=0.0),
    lambda: PLawParams(alpha=0.5),            # positive: the loop would diverge
    lambda: PLawParams(w_theta=0.0, w_offset=0.0),
    lambda: PLawParams(v=2.0),
    lambda: PLawParams(v="fast"),
    lambda: IbvsParams(gain=0.0),
    lambda: IbvsParams(w_x=-1.0),
    lambda: IbvsParams(w_x=0.0, w_theta=0.0),
    lambda: ExitParams(duration=0.0),
    lambda: ExitParams(decay=-0.1),
    lambda: StateMachineParams(rate_hz=5.0),   # below 10 Hz: the Husky would stop
    lambda: StateMachineParams(row_timeout=0.0),
    lambda: StateMachineParams(acquire_frames=0),
    lambda: StateMachineParams(acquire_frames=1.5),
    lambda: StateMachineParams(min_confidence=1.5),
    lambda: IbvsParams(y_ref=-1.0),
    lambda: IbvsParams(y_ref=4 * 512 + 1.0),
])
def test_bad_parameters_raise(make):
    with pytest.raises(ValueError):
        make()


def test_cross_field_errors_name_the_field():
    from croprow_ros1.params import ParamError

    with pytest.raises(ParamError) as exc:
        PLawParams(v=0.8, limits=RobotLimits(max_v=0.5))
    assert exc.value.name == "v"
    with pytest.raises(ParamError) as exc:
        PLawParams(w_theta=0.0, w_offset=0.0)
    assert exc.value.name == "w_offset"
    with pytest.raises(ParamError) as exc:
        IbvsParams(w_x=0.0, w_theta=0.0)
    assert exc.value.name == "w_theta"
    PLawParams(v=0.5, limits=RobotLimits(max_v=0.5))  # the bound itself is allowed


def test_d435i_k_is_the_nominal_camera():
    from croprow_ros1.control.params import d435i_k

    assert d435i_k() == [610.0, 0.0, 319.5, 0.0, 610.0, 239.5, 0.0, 0.0, 1.0]
    k = d435i_k(1280)
    assert k[0] == k[4] == 1220.0 and (k[2], k[5]) == (639.5, 479.5)


def test_camera_info_scaled_to_scan_space():
    cam = CameraIntrinsics.d435i_640x480()
    assert cam.fx == pytest.approx(610 * 512 / 640)
    assert cam.fy == pytest.approx(610 * 512 / 480)
    # the image centre stays the scan centre (pixel-centre convention of cv2.resize)
    assert cam.cx == pytest.approx(255.5) and cam.cy == pytest.approx(255.5)
    assert (cam.width, cam.height) == (512, 512)
    with pytest.raises(ValueError):
        CameraIntrinsics.from_camera_info([1, 2, 3], 640, 480)
    with pytest.raises(ValueError):
        CameraIntrinsics.from_camera_info([0, 0, 0, 0, 0, 0, 0, 0, 1], 640, 480)


D435I = [610.0, 0.0, 319.5, 0.0, 610.0, 239.5, 0.0, 0.0, 1.0]


@pytest.mark.parametrize("k, size, match", [
    (D435I, (2, 2), "implausible"),                         # 2x2 px with a 640x480 K
    ([1e-9, 0, 319.5, 0, 1e-9, 239.5, 0, 0, 1], (640, 480), "field of view"),
    ([5.0, 0, 319.5, 0, 5.0, 239.5, 0, 0, 1], (640, 480), "field of view"),   # 176 deg
    ([1e6, 0, 319.5, 0, 1e6, 239.5, 0, 0, 1], (640, 480), "field of view"),   # 0.04 deg
    (D435I, (100, 100), "principal point"),                  # K of a bigger image
    ([610, 0, 319.5, 0, 610, 239.5, 0, 0, 0], (640, 480), "not \\[fx"),
    ([610, 0, 319.5, 0, 150, 239.5, 0, 0, 1], (640, 480), "fx/fy"),
    ([610, 0, math.nan, 0, 610, 239.5, 0, 0, 1], (640, 480), "finite"),
    ([0.0] * 8 + [1.0], (640, 480), "uncalibrated"),
])
def test_implausible_camera_info_is_rejected(k, size, match):
    with pytest.raises(ValueError, match=match):
        CameraIntrinsics.from_camera_info(k, *size)


def test_plausible_camera_infos_pass():
    for k, size in ((D435I, (640, 480)), ([900, 0, 639.5, 0, 900, 359.5, 0, 0, 1], (1280, 720)),
                    ([3000, 0, 2000, 0, 3000, 1500, 0, 0, 1], (4000, 3000)),
                    ([200, 0, 320, 0, 200, 240, 0, 0, 1], (640, 480))):   # 116 deg wide angle
        CameraIntrinsics.from_camera_info(k, *size)
