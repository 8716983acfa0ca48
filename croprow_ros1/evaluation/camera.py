"""Ground-plane camera model: the image change when the camera's height, tilt or roll changes.

A field is (locally) a plane, so two views of it by cameras with different poses are related
by a homography. The reference camera looks down the rows from height 1 with its optical axis
``PITCH_DEG`` below the horizon and a square field of view of ``FOV_DEG`` (a model of the CRDLD
camera after the resize to a square image: the rows converge towards a vanishing point just
above the top border). A higher camera sees more rows, each narrower; a camera tilted down sees
the ground nearer the robot; a rolled camera turns the image about its centre.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

PITCH_DEG = 36.0   # optical axis below the horizon, reference camera
FOV_DEG = 56.0     # vertical = horizontal field of view of the square image
#: The horizon must stay this far above the image's top border (else the top rows would show sky).
HORIZON_MARGIN_DEG = 2.0


def _ground_to_image(size: int, height: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    """3x3 homography: ground point (X right, Y forward, 1) -> image pixel (homogeneous)."""
    f = 0.5 * size / math.tan(math.radians(FOV_DEG) / 2)
    k = np.array([[f, 0, (size - 1) / 2], [0, f, (size - 1) / 2], [0, 0, 1]])
    p = math.radians(pitch_deg)
    s, c = math.sin(p), math.cos(p)
    r = np.array([[1, 0, 0], [0, -s, -c], [0, c, -s]], float)  # rows: camera x, y, z in the world
    a = math.radians(roll_deg)
    roll = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    r = roll @ r
    centre = np.array([0.0, 0.0, height])
    return k @ np.column_stack([r[:, 0], r[:, 1], -r @ centre])


def max_tilt_up_deg() -> float:
    """Largest upward tilt [deg] that keeps the horizon above the image."""
    return PITCH_DEG - FOV_DEG / 2 - HORIZON_MARGIN_DEG


def _zoom(size: int, z: float) -> np.ndarray:
    c = (size - 1) / 2
    return np.array([[z, 0, c * (1 - z)], [0, z, c * (1 - z)], [0, 0, 1.0]])


def _inside(m: np.ndarray, size: int) -> bool:
    t = np.linspace(0, size - 1, 9)
    edge = np.concatenate([np.stack([t, np.zeros_like(t)], 1), np.stack([t, np.full_like(t, size - 1)], 1),
                           np.stack([np.zeros_like(t), t], 1), np.stack([np.full_like(t, size - 1), t], 1)])
    q = m @ np.column_stack([edge, np.ones(len(edge))]).T
    if np.any(q[2] <= 0):
        return False
    xy = q[:2] / q[2]
    return bool(np.all(xy >= -0.5) and np.all(xy <= size - 0.5))


def camera_homography(size: int, height_scale: float = 1.0, tilt_deg: float = 0.0,
                      roll_deg: float = 0.0, fit: bool = True) -> np.ndarray:
    """3x3 M mapping a pixel of the moved camera's image to the reference image's pixel.

    ``height_scale`` > 1: camera higher; ``tilt_deg`` > 0: tilted down (more ground near the
    robot); ``roll_deg`` > 0: the image content turns clockwise. Use with
    ``warp_camera`` (cv2.WARP_INVERSE_MAP semantics). ``fit``: the moved camera gets the
    narrowest-needed longer focal length (a zoom about the image centre, never wider than the
    reference) so that its whole view lies inside the recorded image: nothing is invented at the
    borders (no mirrored rows).
    """
    if height_scale <= 0:
        raise ValueError(f"height_scale must be > 0, got {height_scale}")
    if -tilt_deg > max_tilt_up_deg():
        raise ValueError(f"tilt {tilt_deg} deg puts the horizon into the image "
                         f"(up to {-max_tilt_up_deg():.1f} deg allowed)")
    ref = _ground_to_image(size, 1.0, PITCH_DEG, 0.0)
    new = _ground_to_image(size, height_scale, PITCH_DEG + tilt_deg, roll_deg)
    m = ref @ np.linalg.inv(new)
    if not fit or _inside(m, size):
        return m
    lo, hi = 0.05, 1.0  # zoom factor: lo fits, hi does not
    for _ in range(16):  # zoom to within 1e-5
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _inside(m @ _zoom(size, mid), size) else (lo, mid)
    return m @ _zoom(size, lo)


def warp_camera(img: np.ndarray, m: np.ndarray, interpolation: int = cv2.INTER_LINEAR) -> np.ndarray:
    """The moved camera's view of ``img`` (square); borders reflect (the field goes on)."""
    s = img.shape[0]
    return cv2.warpPerspective(np.ascontiguousarray(img), m, (img.shape[1], s),
                               flags=interpolation | cv2.WARP_INVERSE_MAP,
                               borderMode=cv2.BORDER_REFLECT_101)
