"""Debug overlay in the scan space: mask tint, anchor ROI, triangle ROI, detected row, EOR line."""

from __future__ import annotations

import math

import cv2
import numpy as np

from .. import SCAN_SIZE
from .detection import RowDetection
from .scan import SHIFTS_ALL_FAILED, ScanParams, candidate_range, prepare_mask


def draw_overlay(bgr: np.ndarray, mask: np.ndarray | None, det: RowDetection,
                 params: ScanParams | None = None) -> np.ndarray:
    """A 512x512 BGR picture of what the scan saw and found (input images of any size)."""
    p = params or ScanParams()
    img = cv2.resize(bgr, (SCAN_SIZE, SCAN_SIZE), interpolation=cv2.INTER_AREA) if bgr.shape[:2] != (
        SCAN_SIZE, SCAN_SIZE) else bgr.copy()
    if mask is not None:
        m = prepare_mask(mask)  # the scan's own mask as it is (already prepared: no copy)
        tint = np.zeros_like(img)
        tint[..., 2] = 255
        img = (img * (1 - 0.5 * m[..., None]) + tint * (0.5 * m[..., None])).astype(np.uint8)
    h = p.band_height
    band = min(det.shifts, p.max_shifts)
    x0, x1 = int(p.anchor_x_min * SCAN_SIZE), int(p.anchor_x_max * SCAN_SIZE)
    cv2.rectangle(img, (x0, band * h), (x1, (band + 1) * h), (255, 128, 0), 1)
    if det.valid:
        ax, bx = round(det.anchor_x), round(det.bottom_x)
        lo, hi = candidate_range(det.anchor_x if det.shifts != SHIFTS_ALL_FAILED else p.fallback_anchor)
        tri = np.array([[ax, 0], [lo, SCAN_SIZE - 1], [hi, SCAN_SIZE - 1]], np.int32)
        cv2.polylines(img, [tri], True, (0, 255, 255), 1)
        cv2.line(img, (ax, int(det.anchor_y)), (bx, int(det.bottom_y)), (0, 255, 0), 3)
        cv2.circle(img, (ax, 4), 5, (255, 0, 255), -1)
    for value, colour in ((det.eor_raw, (0, 128, 255)), (det.eor_filtered, (0, 255, 0))):
        if math.isfinite(value):
            cv2.line(img, (0, int(value)), (SCAN_SIZE - 1, int(value)), colour, 2)
    text = (f"theta {det.heading_error_deg:+.1f} deg  dP {det.lateral_offset_px:+.0f} px  n {det.shifts}"
            if det.valid else f"no row  n {det.shifts}")
    cv2.putText(img, text, (8, SCAN_SIZE - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 2)
    return img
