"""The detected row on the ground, and the camera pose as a transform (rviz, tf).

Frames as in :mod:`croprow_ros1.control.geometry`: base_link (x forward, y left, z up, on the
ground) and the camera's optical frame (x right, y down, z along the optical axis, REP-103
``*_optical_frame``) pitched ``tilt`` below the horizontal, ``forward`` ahead and ``height``
above base_link, on the centre line. Pixels are scan-space (512 x 512) with scan-space
intrinsics. Pure numpy, no ROS.
"""

from __future__ import annotations

import math

import numpy as np

from .geometry import c_R_e
from .params import CameraIntrinsics, CameraMounting


def pixel_to_ground(u: float, v: float, mount: CameraMounting, cam: CameraIntrinsics
                    ) -> tuple[float, float] | None:
    """Ground point (x, y) [m] in base_link seen at pixel (u, v); None at or above the horizon."""
    d_c = np.array([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0])
    d_e = c_R_e(mount.tilt).T @ d_c            # ray direction in base_link
    if not np.all(np.isfinite(d_e)) or d_e[2] >= -1e-6:
        return None
    t = mount.height / -d_e[2]
    return float(mount.forward + t * d_e[0]), float(t * d_e[1])


def row_on_ground(anchor: tuple[float, float], bottom: tuple[float, float],
                  mount: CameraMounting, cam: CameraIntrinsics, n: int = 12,
                  max_range: float = 15.0) -> list[tuple[float, float]]:
    """Ground points [m] of the image segment anchor A -> bottom point P_r (the part below the
    horizon and within ``max_range`` of base_link); [] when nothing of it lies on the ground."""
    (ax, ay), (bx, by) = anchor, bottom
    if not all(math.isfinite(x) for x in (ax, ay, bx, by)):
        return []
    pts = []
    for k in np.linspace(0.0, 1.0, n):
        p = pixel_to_ground(ax + k * (bx - ax), ay + k * (by - ay), mount, cam)
        if p is not None and math.hypot(*p) <= max_range:
            pts.append(p)
    return pts


def band_on_ground(band_start: float, band_end: float, mount: CameraMounting,
                   cam: CameraIntrinsics, width: float = 512.0, max_range: float = 15.0
                   ) -> list[tuple[float, float]]:
    """Ground quadrilateral [m] (4 corners, closed order) of the image rows band_start..band_end
    [px] across the image width; [] when the band lies above the horizon."""
    corners = []
    for u, v in ((0.0, band_start), (width - 1.0, band_start), (width - 1.0, band_end),
                 (0.0, band_end)):
        p = pixel_to_ground(u, v, mount, cam)
        if p is None or math.hypot(*p) > max_range:
            return []
        corners.append(p)
    return corners


def rotation_to_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s
    q = np.array([x, y, z, w])
    q /= np.linalg.norm(q)
    return tuple(float(c) for c in q)


def quaternion_to_rotation(q) -> np.ndarray:
    x, y, z, w = (float(c) for c in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError(f"not a rotation quaternion: {q}")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def mounting_to_transform(mount: CameraMounting):
    """base_link -> camera optical frame: (translation (x, y, z) [m], quaternion (x, y, z, w)),
    as tf publishes it (the optical frame's axes expressed in base_link)."""
    return (mount.forward, 0.0, mount.height), rotation_to_quaternion(c_R_e(mount.tilt).T)


def mounting_from_transform(translation, quaternion, tol_m: float = 0.05,
                            tol_deg: float = 3.0) -> tuple[CameraMounting, list[str]]:
    """CameraMounting (height, tilt, forward) of a base_link -> optical-frame transform, and the
    ways the transform departs from the model (a lateral offset, roll or yaw beyond the
    tolerances), for a warning. Raises ValueError when it is not a usable camera pose."""
    tx, ty, tz = (float(c) for c in translation)
    R = quaternion_to_rotation(quaternion)      # columns: optical axes in base_link
    z_axis, x_axis = R[:, 2], R[:, 0]           # optical axis, image right
    tilt = math.atan2(-z_axis[2], math.hypot(z_axis[0], z_axis[1]))
    yaw = math.degrees(math.atan2(z_axis[1], z_axis[0]))
    roll = math.degrees(math.asin(max(-1.0, min(1.0, x_axis[2]))))
    notes = []
    if abs(ty) > tol_m:
        notes.append(f"camera {ty:+.2f} m off the centre line (the model assumes 0)")
    if abs(yaw) > tol_deg:
        notes.append(f"camera yawed {yaw:+.1f} deg")
    if abs(roll) > tol_deg:
        notes.append(f"camera rolled {roll:+.1f} deg")
    mount = CameraMounting(height=tz, tilt=tilt, forward=tx)  # validates the ranges
    return mount, notes
