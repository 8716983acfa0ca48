"""control/ground.py's rules: the ground point of a pixel against the pinhole model written out
by hand, the row's and the exit band's ground points (range, count, order, horizon), and the
camera pose <-> tf transform for rotations of every kind (each branch of the quaternion
conversion, scaled and bad quaternions, roll / yaw / offset reported at their tolerances)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from croprow_ros1.control import CameraIntrinsics, CameraMounting
from croprow_ros1.control import ground as G
from croprow_ros1.control.geometry import c_R_e

CAM = CameraIntrinsics(fx=470.0, fy=430.0, cx=250.0, cy=262.0, width=512, height=512)
MOUNTS = [CameraMounting(height=1.0, tilt=math.radians(35.0), forward=0.4),
          CameraMounting(height=0.6, tilt=math.radians(12.0), forward=-0.3),
          CameraMounting(height=2.5, tilt=math.radians(70.0), forward=1.2)]


def horizon_row(mount, cam):
    """Image row [px] of the horizon (the rows' vanishing point): the ray tilt above the
    optical axis (also test_ground.py's)."""
    return cam.cy - cam.fy * math.tan(mount.tilt)


def ground_by_hand(u, v, mount, cam):
    """The ground point seen at (u, v), from the camera's angles: the pixel's ray is pitched
    tilt + atan((v - cy) / fy) below the horizontal in the image's central plane, and
    (u - cx) / fx to the right per metre along the optical axis."""
    a = (u - cam.cx) / cam.fx
    b = (v - cam.cy) / cam.fy
    s, c = math.sin(mount.tilt), math.cos(mount.tilt)
    down = b * c + s          # the ray's downward component (optical z = 1)
    ahead = c - b * s         # its forward component
    t = mount.height / down
    return mount.forward + t * ahead, -t * a


def rot(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    x, y, z = axis
    K = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


@pytest.mark.parametrize('mount', MOUNTS)
def test_pixel_to_ground_is_the_pinhole_ray_on_the_ground(mount):
    uvs = [(u, v) for u in (0.0, 100.0, 250.0, 511.0) for v in (262.0, 300.0, 400.0, 511.0)
           if v > horizon_row(mount, CAM) + 1.0]
    assert len(uvs) >= 8
    for u, v in uvs:
        x, y = G.pixel_to_ground(u, v, mount, CAM)
        assert (x, y) == pytest.approx(ground_by_hand(u, v, mount, CAM), rel=1e-9, abs=1e-9)
        assert isinstance(x, float) and isinstance(y, float)


def test_left_of_the_image_is_left_of_the_robot_and_below_is_nearer():
    m = MOUNTS[0]
    left = G.pixel_to_ground(CAM.cx - 100.0, 400.0, m, CAM)
    right = G.pixel_to_ground(CAM.cx + 100.0, 400.0, m, CAM)
    assert left[1] > 0.0 > right[1] and left[1] == pytest.approx(-right[1])
    near, far = G.pixel_to_ground(CAM.cx, 500.0, m, CAM), G.pixel_to_ground(CAM.cx, 300.0, m, CAM)
    assert m.forward < near[0] < far[0]


@pytest.mark.filterwarnings('ignore:invalid value:RuntimeWarning')  # the NaN pixel's ray
def test_the_horizon_and_non_finite_pixels_are_no_ground():
    m = MOUNTS[0]
    h = horizon_row(m, CAM)
    assert G.pixel_to_ground(CAM.cx, h, m, CAM) is None          # the ray is level
    assert G.pixel_to_ground(CAM.cx, h - 20.0, m, CAM) is None   # it points up
    assert G.pixel_to_ground(CAM.cx, h + 0.05, m, CAM) is not None  # just below: far, but ground
    for u, v in ((math.nan, 400.0), (CAM.cx, math.nan), (math.inf, 400.0)):
        assert G.pixel_to_ground(u, v, m, CAM) is None


def test_row_on_ground_samples_the_segment_evenly_and_in_order():
    m = MOUNTS[0]
    a, b = (200.0, 300.0), (300.0, 500.0)
    for n in (2, 5, 12):
        pts = G.row_on_ground(a, b, m, CAM, n=n)
        ks = np.linspace(0.0, 1.0, n)
        want = [ground_by_hand(a[0] + k * (b[0] - a[0]), a[1] + k * (b[1] - a[1]), m, CAM)
                for k in ks]
        assert np.allclose(pts, want, rtol=1e-9, atol=1e-9)
    assert len(G.row_on_ground(a, b, m, CAM)) == 12  # the default count


def test_row_on_ground_drops_the_part_beyond_range_and_above_the_horizon():
    m = MOUNTS[0]
    h = horizon_row(m, CAM)
    a, b = (CAM.cx, h - 40.0), (CAM.cx, 511.0)
    pts = G.row_on_ground(a, b, m, CAM, n=50, max_range=6.0)
    assert pts and all(math.hypot(*p) <= 6.0 for p in pts)
    # the kept samples are exactly those below the horizon whose point lies within range
    ks = np.linspace(0.0, 1.0, 50)
    kept = []
    for k in ks:
        v = a[1] + k * (b[1] - a[1])
        if v > h:
            p = ground_by_hand(CAM.cx, v, m, CAM)
            if math.hypot(*p) <= 6.0:
                kept.append(p)
    assert np.allclose(pts, kept, rtol=1e-9, atol=1e-9)
    # a range exactly at a sample's distance keeps that sample
    last = pts[0]
    again = G.row_on_ground(a, b, m, CAM, n=50, max_range=math.hypot(*last))
    assert again[0] == pytest.approx(last)
    assert G.row_on_ground((CAM.cx, h - 50.0), (CAM.cx, h - 10.0), m, CAM) == []
    # the default range is 15 m: a row seen up to 30 m ahead keeps its points within 15 m
    v30 = next(v for v in np.arange(h + 0.01, 511.0, 0.01)
               if ground_by_hand(CAM.cx, v, m, CAM)[0] < 30.0)
    pts = G.row_on_ground((CAM.cx, v30), (CAM.cx, 511.0), m, CAM, n=200)
    assert 14.8 < max(x for x, _ in pts) <= 15.0
    assert G.row_on_ground((CAM.cx, 0.0), (CAM.cx, math.inf), m, CAM) == []


def test_band_on_ground_is_the_bands_four_corners_in_order():
    m = MOUNTS[0]
    band = G.band_on_ground(300.0, 380.0, m, CAM, width=400.0)
    want = [ground_by_hand(u, v, m, CAM)
            for u, v in ((0.0, 300.0), (399.0, 300.0), (399.0, 380.0), (0.0, 380.0))]
    assert np.allclose(band, want, rtol=1e-9, atol=1e-9)
    default = G.band_on_ground(300.0, 380.0, m, CAM)
    assert default[1] == pytest.approx(ground_by_hand(511.0, 300.0, m, CAM))
    h = horizon_row(m, CAM)
    assert G.band_on_ground(h - 30.0, 380.0, m, CAM) == []   # its far edge above the horizon
    far = max(math.hypot(*p) for p in want)
    assert G.band_on_ground(300.0, 380.0, m, CAM, width=400.0, max_range=far - 0.01) == []
    assert len(G.band_on_ground(300.0, 380.0, m, CAM, width=400.0, max_range=far)) == 4
    # the default range is 15 m
    v = next(v for v in np.arange(h + 0.01, 511.0, 0.01)
             if max(math.hypot(*ground_by_hand(u, v, m, CAM)) for u in (0.0, 511.0)) < 15.5)
    assert G.band_on_ground(v, 380.0, m, CAM) == []
    assert len(G.band_on_ground(v, 380.0, m, CAM, max_range=15.5)) == 4


# ---- camera pose <-> transform ------------------------------------------------------------------

ROTATIONS = [np.eye(3), rot((1, 0, 0), math.pi), rot((0, 1, 0), math.pi),
             rot((0, 0, 1), math.pi), rot((1, 2, 3), 2.9), rot((3, -1, 0.5), 3.0),
             rot((0.2, 1, -0.1), 3.1), rot((0.1, 0.2, 1), 2.8), rot((1, 1, 1), 0.4),
             rot((0.3, -0.2, 0.9), -1.2)]


def quat_by_hand(R):
    """A unit quaternion (x, y, z, w) of R from its angle and axis (Rodrigues)."""
    angle = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0)))
    if angle < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    if abs(angle - math.pi) < 1e-9:
        axis = np.sqrt(np.maximum(np.diag(R) + 1.0, 0.0) / 2.0)
        i = int(np.argmax(axis))
        axis = np.array([R[i, j] + (i == j) for j in range(3)], float)
        axis /= np.linalg.norm(axis)
    else:
        axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        axis /= 2.0 * math.sin(angle)
    return np.array([*(math.sin(angle / 2) * axis), math.cos(angle / 2)])


@pytest.mark.parametrize('k', range(len(ROTATIONS)))
def test_rotation_to_quaternion_on_every_branch(k):
    R = ROTATIONS[k]
    q = np.array(G.rotation_to_quaternion(R))
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
    want = quat_by_hand(R)
    assert min(np.abs(q - want).max(), np.abs(q + want).max()) < 1e-9  # q and -q: one rotation
    assert G.quaternion_to_rotation(q) == pytest.approx(R, abs=1e-9)


def test_the_branches_are_the_ones_meant():
    # trace > 0 and each largest diagonal element: the formulas of the four branches
    assert G.rotation_to_quaternion(np.eye(3)) == pytest.approx((0.0, 0.0, 0.0, 1.0))
    assert np.abs(G.rotation_to_quaternion(rot((1, 0, 0), math.pi))) == \
        pytest.approx((1.0, 0.0, 0.0, 0.0), abs=1e-12)
    assert np.abs(G.rotation_to_quaternion(rot((0, 1, 0), math.pi))) == \
        pytest.approx((0.0, 1.0, 0.0, 0.0), abs=1e-12)
    assert np.abs(G.rotation_to_quaternion(rot((0, 0, 1), math.pi))) == \
        pytest.approx((0.0, 0.0, 1.0, 0.0), abs=1e-12)
    q = G.rotation_to_quaternion(rot((0, 0, 1), math.pi / 2))
    assert q == pytest.approx((0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)))
    assert all(isinstance(c, float) for c in q)


def test_quaternion_to_rotation_normalises_and_refuses_non_rotations():
    s = math.sqrt(0.5)
    Rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert G.quaternion_to_rotation((0.0, 0.0, s, s)) == pytest.approx(Rz, abs=1e-12)
    assert G.quaternion_to_rotation((0.0, 0.0, 3.0, 3.0)) == pytest.approx(Rz, abs=1e-12)
    Rx = G.quaternion_to_rotation((0.5, 0.0, 0.0, -0.5))   # -90 deg about x
    assert Rx == pytest.approx(np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]), abs=1e-12)
    for k in range(len(ROTATIONS)):
        q = quat_by_hand(ROTATIONS[k])
        assert G.quaternion_to_rotation(q * 0.01) == pytest.approx(ROTATIONS[k], abs=1e-9)
    for bad in ((0.0, 0.0, 0.0, 0.0), (1e-10, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 1.0),
                (math.inf, 0.0, 0.0, 1.0)):
        with pytest.raises(ValueError, match='not a rotation quaternion'):
            G.quaternion_to_rotation(bad)
    assert G.quaternion_to_rotation((0.0, 0.0, 0.0, 2e-9)) == pytest.approx(np.eye(3))


@pytest.mark.parametrize('mount', MOUNTS)
def test_mounting_to_transform_is_the_optical_frame_in_base_link(mount):
    t, q = G.mounting_to_transform(mount)
    assert t == (mount.forward, 0.0, mount.height)
    R = G.quaternion_to_rotation(q)
    assert R == pytest.approx(c_R_e(mount.tilt).T, abs=1e-12)
    # the optical axis looks ahead and down by the tilt, image right is the robot's right
    assert R[:, 2] == pytest.approx([math.cos(mount.tilt), 0.0, -math.sin(mount.tilt)], abs=1e-12)
    assert R[:, 0] == pytest.approx([0.0, -1.0, 0.0], abs=1e-12)
    back, notes = G.mounting_from_transform(t, q)
    assert notes == []
    assert (back.height, back.tilt, back.forward) == pytest.approx(
        (mount.height, mount.tilt, mount.forward), abs=1e-12)


def posed(mount, yaw_deg=0.0, roll_deg=0.0):
    """The optical frame's rotation of ``mount`` yawed about base_link z and rolled about the
    optical axis."""
    R = c_R_e(mount.tilt).T
    R = rot((0, 0, 1), math.radians(yaw_deg)) @ R @ rot((0, 0, 1), math.radians(roll_deg))
    return G.rotation_to_quaternion(R)


def test_roll_yaw_and_offset_are_reported_beyond_their_tolerances_only():
    m = MOUNTS[0]
    t = (m.forward, 0.0, m.height)
    _, notes = G.mounting_from_transform(t, posed(m, yaw_deg=2.9, roll_deg=-2.9))
    assert notes == []
    _, notes = G.mounting_from_transform((m.forward, 0.049, m.height), posed(m))
    assert notes == []
    _, notes = G.mounting_from_transform((m.forward, -0.06, m.height), posed(m))
    assert notes == ['camera -0.06 m off the centre line (the model assumes 0)']
    _, notes = G.mounting_from_transform(t, posed(m, yaw_deg=-4.0))
    assert notes == ['camera yawed -4.0 deg']
    _, notes = G.mounting_from_transform(t, posed(m, yaw_deg=3.5))   # the default: 3 deg
    assert notes == ['camera yawed +3.5 deg']
    # a turn r about the optical axis tilts the image's right axis by asin(sin r cos tilt)
    # against the ground (a camera looking straight down has no roll of its horizon)
    _, notes = G.mounting_from_transform(t, posed(m, roll_deg=5.0))
    roll = math.degrees(math.asin(math.sin(math.radians(5.0)) * math.cos(m.tilt)))
    assert notes == [f'camera rolled {-roll:+.1f} deg'] and roll > 3.0
    _, notes = G.mounting_from_transform(t, posed(m, roll_deg=-3.2))
    assert notes == []   # 2.6 deg
    _, notes = G.mounting_from_transform((m.forward, 0.3, m.height),
                                         posed(m, yaw_deg=8.0, roll_deg=-6.0))
    assert [n.split()[1] for n in notes] == ['+0.30', 'yawed', 'rolled']
    # the tolerances are parameters
    _, notes = G.mounting_from_transform((m.forward, 0.1, m.height), posed(m, yaw_deg=4.0),
                                         tol_m=0.2, tol_deg=5.0)
    assert notes == []
    _, notes = G.mounting_from_transform(t, posed(m, yaw_deg=1.0), tol_deg=0.5)
    assert notes == ['camera yawed +1.0 deg']


def test_the_tilt_of_a_yawed_or_rolled_camera_is_its_pitch():
    m = MOUNTS[1]
    back, _ = G.mounting_from_transform((m.forward, 0.0, m.height), posed(m, yaw_deg=20.0))
    assert back.tilt == pytest.approx(m.tilt, abs=1e-12)   # yaw does not change the pitch
    back, _ = G.mounting_from_transform((m.forward, 0.0, m.height), posed(m, roll_deg=30.0))
    assert back.tilt == pytest.approx(m.tilt, abs=1e-12)   # nor does a roll about the axis
    assert back.forward == m.forward and back.height == m.height


def test_a_transform_that_is_no_camera_pose_is_refused():
    m = MOUNTS[0]
    level = G.rotation_to_quaternion(c_R_e(0.0).T)         # looking at the horizon
    with pytest.raises(ValueError):
        G.mounting_from_transform((0.4, 0.0, 1.0), level)
    up = G.rotation_to_quaternion(c_R_e(-0.3).T)           # looking up
    with pytest.raises(ValueError):
        G.mounting_from_transform((0.4, 0.0, 1.0), up)
    with pytest.raises(ValueError):
        G.mounting_from_transform((3.0, 0.0, 1.0), posed(m))   # 3 m ahead of base_link
    with pytest.raises(ValueError):
        G.mounting_from_transform((0.4, 0.0, 0.0), posed(m))   # on the ground
