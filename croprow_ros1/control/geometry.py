"""Camera-on-robot geometry in numpy: the reference model for the ViSP controller and the simulator.

Frames: base_link ``e`` (x forward, y left, z up, on the ground under the rotation centre) and the
camera ``c`` (x right, y down, z along the optical axis), pitched ``tilt`` below the horizontal,
``forward`` ahead of and ``height`` above base_link. Image points are normalised, x = X/Z, y = Y/Z.

The row-following features are those of Cherubini and Chaumette's formulation (as used by the
baseline's controller): the row line of the image with its interaction matrix, the line lying on
the ground plane. Lines are in ViSP's (rho, theta) form, x*cos(theta) + y*sin(theta) = rho, with
theta in (-pi/2, pi/2] so that near-vertical lines have theta near 0. ``line_interaction`` is
written from Chaumette's line interaction matrix independently of ViSP and cross-checks it.
"""

from __future__ import annotations

import math

import numpy as np

from .params import CameraIntrinsics, CameraMounting


def c_R_e(tilt: float) -> np.ndarray:
    """Rotation of base_link axes into camera axes for a camera pitched ``tilt`` down."""
    s, c = math.sin(tilt), math.cos(tilt)
    # columns: base x (forward), y (left), z (up) expressed in the camera frame
    return np.array([[0.0, -1.0, 0.0],
                     [-s, 0.0, -c],
                     [c, 0.0, -s]])


def c_M_e(mount: CameraMounting) -> np.ndarray:
    """Homogeneous transform from base_link to the camera (points: X_c = cMe @ X_e)."""
    R = c_R_e(mount.tilt)
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = -R @ np.array([mount.forward, 0.0, mount.height])
    return M


def skew(t: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])


def velocity_twist(M: np.ndarray) -> np.ndarray:
    """6x6 twist transform of ``M`` = aMb: (v_a, w_a) = V @ (v_b, w_b), as vpVelocityTwistMatrix."""
    R, t = M[:3, :3], M[:3, 3]
    V = np.zeros((6, 6))
    V[:3, :3] = R
    V[:3, 3:] = skew(t) @ R
    V[3:, 3:] = R
    return V


def ground_plane(mount: CameraMounting) -> tuple[float, float, float, float]:
    """Ground plane A X + B Y + C Z + D = 0 in camera coordinates."""
    n = c_R_e(mount.tilt) @ np.array([0.0, 0.0, 1.0])  # up
    return float(n[0]), float(n[1]), float(n[2]), float(mount.height)


def line_from_points(x1: float, y1: float, x2: float, y2: float) -> tuple[float, float]:
    """(rho, theta) of the line through two normalised points, theta in (-pi/2, pi/2]."""
    dx, dy = x2 - x1, y2 - y1
    n = math.hypot(dx, dy)
    if not n > 0.0:
        raise ValueError("the two points coincide")
    ct, st = dy / n, -dx / n           # unit normal
    if ct < 0.0 or (ct == 0.0 and st < 0.0):
        ct, st = -ct, -st
    theta = math.atan2(st, ct)
    return x1 * ct + y1 * st, theta


def pixel_to_normalised(u: float, v: float, cam: CameraIntrinsics) -> tuple[float, float]:
    return (u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy


def line_interaction(rho: float, theta: float, plane: tuple[float, float, float, float]
                     ) -> np.ndarray:
    """2x6 interaction matrix of (rho, theta) for a line on ``plane`` (Chaumette 1990).

    With 1/Z = a*x + b*y + c on the plane (a, b, c = -A/D, -B/D, -C/D):
    L_rho   = [l_r cos, l_r sin, -l_r rho, (1 + rho^2) sin, -(1 + rho^2) cos, 0]
    L_theta = [l_t cos, l_t sin, -l_t rho, -rho cos, -rho sin, -1]
    with l_t = b cos - a sin and l_r = -(a rho cos + b rho sin + c).
    """
    A, B, C, D = plane
    a, b, c = -A / D, -B / D, -C / D
    co, si = math.cos(theta), math.sin(theta)
    lt = b * co - a * si
    lr = -(a * rho * co + b * rho * si + c)
    return np.array([
        [lr * co, lr * si, -lr * rho, (1 + rho * rho) * si, -(1 + rho * rho) * co, 0.0],
        [lt * co, lt * si, -lt * rho, -rho * co, -rho * si, -1.0],
    ])


def point_interaction(x: float, y: float, inv_z: float) -> np.ndarray:
    """2x6 interaction matrix of a normalised image point at inverse depth ``inv_z``."""
    return np.array([[-inv_z, 0.0, x * inv_z, x * y, -(1 + x * x), y],
                     [0.0, -inv_z, y * inv_z, 1 + y * y, -x * y, -x]])


def line_x_at(rho: float, theta: float, y: float) -> float:
    """Normalised x of the line (rho, theta) at normalised image row ``y``."""
    return (rho - y * math.sin(theta)) / math.cos(theta)


def row_features(rho: float, theta: float, y_ref: float) -> np.ndarray:
    """Cherubini-Chaumette row features s = (X, theta): the line's x at row ``y_ref`` (the image
    bottom for P_r) and its angle. The desired features are (0, 0)."""
    return np.array([line_x_at(rho, theta, y_ref), theta])


def row_interaction(rho: float, theta: float, y_ref: float,
                    plane: tuple[float, float, float, float]) -> np.ndarray:
    """2x6 interaction matrix of (X, theta), independent of the ViSP path's chain rule.

    X is not a fixed 3D point: the ground point momentarily seen at (X, y_ref) moves with the
    point interaction matrix while the intersection slides along the line, so
    X_dot = x_dot - (dx/dy) y_dot with dx/dy = -tan(theta) along the line.
    """
    A, B, C, D = plane
    x = line_x_at(rho, theta, y_ref)
    inv_z = -(A * x + B * y_ref + C) / D
    Lp = point_interaction(x, y_ref, inv_z)
    L_x = Lp[0] + math.tan(theta) * Lp[1]
    return np.vstack([L_x, line_interaction(rho, theta, plane)[1]])


def base_jacobian() -> np.ndarray:
    """6x3 map from base_link's (v_x, v_y, omega_z) to its 6D twist."""
    e_J = np.zeros((6, 3))
    e_J[0, 0] = e_J[1, 1] = e_J[5, 2] = 1.0
    return e_J


def row_jacobians(rho: float, theta: float, y_ref: float, mount: CameraMounting) -> np.ndarray:
    """2x3 Jacobian of (X, theta) w.r.t. base_link's (v_x, v_y, omega_z)."""
    V = velocity_twist(c_M_e(mount))
    return row_interaction(rho, theta, y_ref, ground_plane(mount)) @ V @ base_jacobian()


def lateral_rate(J: np.ndarray, w_x: float, w_theta: float) -> float:
    """a = J_w^T W J_lat / J_w^T W J_w [1/m]: the lateral offset's closed-loop pole is -a*v."""
    W = np.diag([w_x, w_theta])
    return float(J[:, 2] @ W @ J[:, 1] / (J[:, 2] @ W @ J[:, 2]))


def ibvs_omega(rho: float, theta: float, y_ref: float, v: float, gain: float, w_x: float,
               w_theta: float, mount: CameraMounting) -> float:
    """Reference (numpy) omega of the ViSP controller's law (unclamped).

    omega = -(J_w^T W J_w)^-1 J_w^T W (gain * e + J_v v), e = (X, theta) - (0, 0).
    """
    J = row_jacobians(rho, theta, y_ref, mount)
    W = np.diag([w_x, w_theta])
    jw, jv = J[:, 2], J[:, 0]
    e = row_features(rho, theta, y_ref)
    return float(-(jw @ W @ (gain * e + jv * v)) / (jw @ W @ jw))


def camera_points(pose: tuple[float, float, float], points_xy: np.ndarray,
                  mount: CameraMounting) -> np.ndarray:
    """Camera coordinates (N x 3) of world ground points (N x 2) seen from robot ``pose``."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.atleast_2d(np.asarray(points_xy, dtype=float)) - np.array([x, y])
    p_e = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1],
                           np.zeros(len(d))])
    M = c_M_e(mount)
    return p_e @ M[:3, :3].T + M[:3, 3]


def project(points_c: np.ndarray, cam: CameraIntrinsics) -> np.ndarray:
    """Pixel coordinates (N x 2) of camera points (N x 3) with Z > 0."""
    pc = np.atleast_2d(points_c)
    return np.column_stack([cam.fx * pc[:, 0] / pc[:, 2] + cam.cx,
                            cam.fy * pc[:, 1] / pc[:, 2] + cam.cy])


def row_line_pixels(pose: tuple[float, float, float], row_y: float, mount: CameraMounting,
                    cam: CameraIntrinsics, y_top: float, y_bottom: float
                    ) -> tuple[float, float, float, float] | None:
    """The image of the infinite ground line ``Y = row_y`` cut at image rows ``y_top`` and
    ``y_bottom``: (ax, ay, bx, by) in pixels, or None when the line is not seen ahead."""
    x, _, yaw = pose
    # two ground points ahead of the camera along the row (the line's image is what matters)
    pts = np.array([[x + 1.0, row_y], [x + 50.0, row_y]])
    pc = camera_points(pose, pts, mount)
    if np.any(pc[:, 2] <= 1e-3) or abs(math.cos(yaw)) < 0.2:
        return None
    uv = project(pc, cam)
    (u1, v1), (u2, v2) = uv
    if abs(v2 - v1) < 1e-9:
        return None
    k = (u2 - u1) / (v2 - v1)
    return u1 + k * (y_top - v1), y_top, u1 + k * (y_bottom - v1), y_bottom


def ground_distance_of_row(v_px: float, mount: CameraMounting, cam: CameraIntrinsics) -> float:
    """Distance [m] ahead of base_link of the ground seen at image row ``v_px`` (image centre
    column); inf at or above the horizon."""
    angle = mount.tilt + math.atan((v_px - cam.cy) / cam.fy)
    if angle <= 0.0:
        return math.inf
    return mount.forward + mount.height / math.tan(angle)
