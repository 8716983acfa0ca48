"""The shift suite: documented changes of light, camera and optics at three severities.

Every shift is a function ``(bgr, label, severity, rng) -> (bgr, label)`` on a camera image
(H x W x 3 uint8, BGR) and its binary row label (512 x 512 uint8 0/1, the scan space). A
photometric shift leaves the label alone; a geometric shift moves the camera and maps the
label with the image (the same homography), so the ground truth follows the rows.
Severity 1 is mild, 2 a clearly different field day or camera, 3 the hardest case a robot
should still cope with. The numbers are in ``SHIFTS`` (one line per shift, documented in
docs/perception.md); ``rng`` only places the cast shadows.

Photometric shifts work in approximately linear light (sRGB gamma 2.2), as light and sensor
gains do, and return to the camera's gamma afterwards.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from .camera import camera_homography, warp_camera

SEVERITIES = (1, 2, 3)


@dataclass(frozen=True)
class Shift:
    name: str
    kind: str                 # "photometric", "optics", "geometric"
    levels: tuple             # the parameter at severity 1, 2, 3
    unit: str
    description: str
    apply: Callable


def _lin(bgr: np.ndarray) -> np.ndarray:
    return (bgr.astype(np.float32) / 255.0) ** 2.2


def _srgb(lin: np.ndarray) -> np.ndarray:
    return np.clip(np.clip(lin, 0, 1) ** (1 / 2.2) * 255.0 + 0.5, 0, 255).astype(np.uint8)


def _gains_bgr(bgr, r, g, b):
    return _srgb(_lin(bgr) * np.array([b, g, r], np.float32))


def white_balance(bgr, label, level, rng):
    """Yellow cast of another white balance: R x level, B / level (G unchanged), linear light."""
    return _gains_bgr(bgr, level, 1.0, 1.0 / level), label


def colour_temperature(bgr, label, level, rng):
    """Cooler (bluer) light, e.g. shade or overcast: gains R 1/level, G 1/sqrt(level), B level."""
    return _gains_bgr(bgr, 1.0 / level, 1.0 / np.sqrt(level), level), label


def contrast(bgr, label, level, rng):
    """Flat light: every channel pulled towards the image mean, x' = mean + level * (x - mean)."""
    x = bgr.astype(np.float32)
    m = x.mean(axis=(0, 1), keepdims=True)
    return np.clip(m + level * (x - m) + 0.5, 0, 255).astype(np.uint8), label


def exposure(bgr, label, level, rng):
    """Over-exposure: linear light x level, clipped at white."""
    return _srgb(_lin(bgr) * level), label


def gamma(bgr, label, level, rng):
    """Another camera response: x' = 255 (x / 255) ^ level (darker mid-tones)."""
    return np.clip(255.0 * (bgr.astype(np.float32) / 255.0) ** level + 0.5, 0, 255).astype(np.uint8), label


def saturation(bgr, label, level, rng):
    """Desaturation: x' = grey + level * (x - grey), grey = the pixel's channel mean."""
    x = bgr.astype(np.float32)
    g = x.mean(axis=2, keepdims=True)
    return np.clip(g + level * (x - g) + 0.5, 0, 255).astype(np.uint8), label


def low_light(bgr, label, level, rng):
    """Dusk: 1/level of the light, shot noise (2000 e- at full light) and 4 e- read noise,
    then the camera's gain brings the image to half its normal brightness."""
    electrons = _lin(bgr) * (2000.0 / level)
    noisy = electrons + rng.normal(0, 1, electrons.shape).astype(np.float32) * np.sqrt(electrons + 16.0)
    return _srgb(noisy * (level / 2000.0) * 0.5), label


def jpeg(bgr, label, level, rng):
    """JPEG compression at quality ``level``."""
    ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(level)])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return cv2.imdecode(buf, cv2.IMREAD_COLOR), label


def resolution(bgr, label, level, rng):
    """Another camera: the frame delivered at W x H (area resize), 4:3 or 16:9."""
    w, h = level
    interp = cv2.INTER_AREA if w < bgr.shape[1] else cv2.INTER_LINEAR
    return cv2.resize(bgr, (w, h), interpolation=interp), label


def low_res_jpeg(bgr, label, level, rng):
    """A cheap camera on a compressed topic: 320 x 240 and JPEG quality ``level``."""
    small, _ = resolution(bgr, label, (320, 240), rng)
    return jpeg(small, label, level, rng)


def defocus(bgr, label, level, rng):
    """Defocus: Gaussian blur, sigma = level x the image width."""
    return cv2.GaussianBlur(bgr, (0, 0), level * bgr.shape[1]), label


def motion_blur(bgr, label, level, rng):
    """Sideways motion blur (vibration, turning): a horizontal box of level x the image width."""
    n = max(3, round(level * bgr.shape[1]) | 1)
    k = np.zeros((n, n), np.float32)
    k[n // 2] = 1.0 / n
    return cv2.filter2D(bgr, -1, k), label


def shadows(bgr, label, level, rng):
    """Cast shadows with level x the light inside: a band across the field and the robot's own
    shadow in front (severity 3 has both), placed at random (``rng``)."""
    h, w = bgr.shape[:2]
    mask = np.zeros((h, w), np.float32)
    band = rng.random() < 0.5
    if band or level <= 0.3:
        y0 = rng.uniform(0.2, 0.6) * h
        pts = np.array([[0, y0], [w, y0 + rng.uniform(-0.2, 0.2) * h],
                        [w, y0 + 0.35 * h], [0, y0 + 0.3 * h]], np.int32)
        cv2.fillPoly(mask, [pts], 1.0)
    if not band or level <= 0.3:
        cx = rng.uniform(0.35, 0.65) * w
        pts = np.array([[cx - 0.12 * w, 0.45 * h], [cx + 0.12 * w, 0.45 * h], [cx + 0.35 * w, h],
                        [cx - 0.35 * w, h]], np.int32)
        cv2.fillPoly(mask, [pts], 1.0)
    mask = cv2.GaussianBlur(mask, (0, 0), 0.01 * w)
    lin = _lin(bgr) * (1.0 - (1.0 - level) * mask[..., None])
    return _srgb(lin), label


def _camera(bgr, label, height=1.0, tilt=0.0, roll=0.0):
    h, w = bgr.shape[:2]
    size = label.shape[0]
    m = camera_homography(size, height, tilt, roll)
    # the same move in the image's own pixel grid (it may be non-square): scale in and out
    s_img = np.diag([w / size, h / size, 1.0])
    m_img = s_img @ m @ np.linalg.inv(s_img)
    img = warp_camera(bgr, m_img) if (h, w) != (size, size) else warp_camera(bgr, m)
    lab = (warp_camera(label.astype(np.float32), m) > 0.5).astype(np.uint8)
    return img, lab


def camera_height_up(bgr, label, level, rng):
    """Camera mounted higher: height x level (rows narrower, more of them)."""
    return _camera(bgr, label, height=level)


def camera_height_down(bgr, label, level, rng):
    """Camera mounted lower: height x level (rows wider, fewer of them)."""
    return _camera(bgr, label, height=level)


def camera_tilt_down(bgr, label, level, rng):
    """Camera pitched down by ``level`` degrees (nearer ground, rows converge less)."""
    return _camera(bgr, label, tilt=level)


def camera_tilt_up(bgr, label, level, rng):
    """Camera pitched up by ``level`` degrees (further field, rows converge more)."""
    return _camera(bgr, label, tilt=-level)


def camera_roll(bgr, label, level, rng):
    """Camera rolled by ``level`` degrees about its axis (a tilted mount or a side slope)."""
    return _camera(bgr, label, roll=level)


SHIFTS: dict[str, Shift] = {s.name: s for s in [
    Shift("white_balance", "photometric", (1.2, 1.45, 1.8), "R gain (B = 1/gain)",
          "yellow cast of another white balance", white_balance),
    Shift("colour_temperature", "photometric", (1.2, 1.45, 1.8), "B gain (R = 1/gain)",
          "cooler light (shade, overcast)", colour_temperature),
    Shift("contrast", "photometric", (0.7, 0.5, 0.3), "contrast factor", "flat light", contrast),
    Shift("exposure", "photometric", (1.6, 2.5, 4.0), "linear gain", "over-exposure (clipped)", exposure),
    Shift("gamma", "photometric", (1.5, 2.0, 2.8), "exponent", "darker camera response", gamma),
    Shift("saturation", "photometric", (0.6, 0.35, 0.1), "saturation factor", "faded colours", saturation),
    Shift("low_light", "photometric", (8, 24, 64), "light / level", "dusk with sensor noise", low_light),
    Shift("jpeg", "optics", (40, 15, 6), "JPEG quality", "compressed images", jpeg),
    Shift("resolution", "optics", ((640, 480), (424, 240), (320, 240)), "W x H",
          "another camera's resolution and aspect", resolution),
    Shift("low_res_jpeg", "optics", (50, 25, 10), "JPEG quality at 320x240",
          "cheap camera on a compressed topic", low_res_jpeg),
    Shift("defocus", "optics", (0.004, 0.008, 0.014), "sigma / width", "out of focus", defocus),
    Shift("motion_blur", "optics", (0.015, 0.03, 0.05), "length / width", "sideways motion blur",
          motion_blur),
    Shift("shadows", "photometric", (0.6, 0.45, 0.3), "light in the shadow", "cast shadows", shadows),
    Shift("camera_height_up", "geometric", (1.2, 1.45, 1.8), "height factor", "camera mounted higher",
          camera_height_up),
    Shift("camera_height_down", "geometric", (0.85, 0.75, 0.65), "height factor", "camera mounted lower",
          camera_height_down),
    Shift("camera_tilt_down", "geometric", (3.0, 6.0, 10.0), "deg", "camera pitched down", camera_tilt_down),
    Shift("camera_tilt_up", "geometric", (2.0, 3.5, 5.5), "deg", "camera pitched up", camera_tilt_up),
    Shift("camera_roll", "geometric", (2.0, 4.0, 7.0), "deg", "camera rolled", camera_roll),
]}


def apply_shift(name: str, severity: int, bgr: np.ndarray, label: np.ndarray,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Apply shift ``name`` at ``severity`` (1-3); ValueError for an unknown shift or severity."""
    if name not in SHIFTS:
        raise ValueError(f"unknown shift {name!r}; known: {', '.join(SHIFTS)}")
    if severity not in SEVERITIES:
        raise ValueError(f"severity must be one of {SEVERITIES}, got {severity}")
    s = SHIFTS[name]
    return s.apply(bgr, label, s.levels[severity - 1], rng)
