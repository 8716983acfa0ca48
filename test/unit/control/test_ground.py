"""Ground projection of the row and the camera pose <-> transform (rviz markers, tf)."""

import math

import numpy as np
import pytest
from test_ground_rules import horizon_row

from croprow_ros1.control import CameraIntrinsics, CameraMounting
from croprow_ros1.control import ground as G
from croprow_ros1.control.geometry import camera_points, project

MOUNT = CameraMounting(height=1.0, tilt=math.radians(35.0), forward=0.4)
CAM = CameraIntrinsics(fx=488.0, fy=488.0, cx=255.5, cy=255.5, width=512, height=512)


@pytest.mark.parametrize('xy', [(2.0, 0.0), (3.0, 0.5), (1.5, -0.3), (6.0, 1.0)])
def test_pixel_to_ground_inverts_the_camera_model(xy):
    uv = project(camera_points((0.0, 0.0, 0.0), np.array([xy]), MOUNT), CAM)[0]
    back = G.pixel_to_ground(uv[0], uv[1], MOUNT, CAM)
    assert back == pytest.approx(xy, abs=1e-6)


def test_above_the_horizon_is_not_ground():
    assert G.pixel_to_ground(256.0, horizon_row(MOUNT, CAM) - 5.0, MOUNT, CAM) is None


def test_row_and_band_on_the_ground():
    pts = G.row_on_ground((CAM.cx, 0.0), (CAM.cx, 511.0), MOUNT, CAM)
    assert len(pts) >= 10 and all(abs(y) < 1e-9 for _, y in pts)
    xs = [x for x, _ in pts]
    assert xs == sorted(xs, reverse=True) and min(xs) > MOUNT.forward
    band = G.band_on_ground(0.4 * 512, 0.6 * 512, MOUNT, CAM)
    assert len(band) == 4 and band[0][0] > band[3][0]  # band start is farther than its end
    assert G.row_on_ground((math.nan, 0.0), (1.0, 1.0), MOUNT, CAM) == []


def test_transform_round_trip_and_identity_axes():
    t, q = G.mounting_to_transform(MOUNT)
    assert t == (0.4, 0.0, 1.0)
    R = G.quaternion_to_rotation(q)
    assert R[:, 2] @ np.array([1.0, 0.0, 0.0]) == pytest.approx(math.cos(MOUNT.tilt))  # looks ahead
    assert R[:, 0] == pytest.approx([0.0, -1.0, 0.0])  # image right = robot right
    mount, notes = G.mounting_from_transform(t, q)
    assert notes == []
    assert (mount.height, mount.forward) == pytest.approx((1.0, 0.4))
    assert mount.tilt == pytest.approx(MOUNT.tilt)


def test_a_yawed_offset_camera_is_reported_and_a_bad_pose_refused():
    t, q = G.mounting_to_transform(MOUNT)
    yaw = math.radians(10.0)
    Rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    q2 = G.rotation_to_quaternion(Rz @ G.quaternion_to_rotation(q))
    _, notes = G.mounting_from_transform((0.4, 0.2, 1.0), q2)
    assert any('off the centre line' in n for n in notes) and any('yawed' in n for n in notes)
    with pytest.raises(ValueError):
        G.mounting_from_transform((0.4, 0.0, -1.0), q)   # below the ground
    with pytest.raises(ValueError):
        G.mounting_from_transform(t, (0.0, 0.0, 0.0, 0.0))
