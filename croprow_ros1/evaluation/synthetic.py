"""Synthetic crop-row masks with known geometry, for tests, benchmarks and accuracy checks."""

from __future__ import annotations

import cv2
import numpy as np

from .. import SCAN_SIZE


def draw_rows(bottom_c: float, top_c: float, spacing: float, vp_y: float, y_end: int = 0,
              width: int = 6, n_side: int = 4) -> np.ndarray:
    """0/1 mask of rows converging to a vanishing point above the image.

    The central row runs (top_c, 0) -> (bottom_c, H-1); the others are ``spacing`` apart on the
    bottom edge and all start at image row ``y_end`` (> 0: the rows end inside the image).
    """
    h = SCAN_SIZE
    m = np.zeros((h, h), np.uint8)
    vx = top_c + (bottom_c - top_c) / (h - 1) * vp_y
    for k in range(-n_side, n_side + 1):
        b = bottom_c + k * spacing
        x_end = vx + (b - vx) * (y_end - vp_y) / (h - 1 - vp_y)
        cv2.line(m, (round(x_end), y_end), (round(b), h - 1), 1, width)
    return m


def noisy_sequence_mask(rng: np.random.Generator, y_end: int) -> np.ndarray:
    """A blurred, noisy probability-like mask with random central-row geometry and row end."""
    bc, tilt = rng.uniform(220, 290), rng.uniform(-20, 20)
    m = draw_rows(bc, bc - tilt, rng.uniform(150, 230), rng.uniform(-400, -150), y_end=y_end)
    m = cv2.GaussianBlur(m.astype(np.float32), (0, 0), 2.0)
    m /= m.max()
    return m + rng.normal(0, 0.03, m.shape).astype(np.float32)
