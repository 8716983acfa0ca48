"""Near-field search for a curved row: the straight row line the lower image half supports.

The triangle scan and its wide search model a row as one straight line over the whole image.
A curved row (a field bending on a radius of 10-50 m) is not one: seen from the default camera
(1 m, 35 deg) the ground at the image top lies about 4 m ahead of the bottom, and a row on a
25 m radius bends there by about 0.3 m against its tangent at the image bottom. Where the robot
stands at an angle to such a row (an acquisition at a start heading of 10 deg, the outside of the
bend ahead) its far part crosses the anchor band so slanted that no column holds the anchor
threshold (21-23 row pixels against 40 in every band: no row), and a line through the whole row
is seen on too few image rows for the wide search (its 60 % support within 3 px), or scores a
confidence of 0.12-0.16 (seen on a third of the rows): no good row, the robot never starts.

Near the robot the same row is nearly straight: the lower half of the image (1.1-1.9 m ahead with
the default camera) deviates from its tangent by a few millimetres. ``near_field_scan`` searches
straight lines there (the wide search's grid of tops and bottoms, summed over the lower half
only), takes the peak line whose bottom lies nearest W/2 (the central row's definition), refines
it on a 1 px grid and accepts it when the mask shows it on ``NEAR_MIN_SUPPORT`` of the lower
half's rows and the row it belongs to goes on up the image (``row_continues``): traced upward
from the line through the row pixels, allowing its bend, it reaches the top anchor band. That
last test is what keeps the row's end a row's end: there the rows stop below the top band and
the scan's shifted rows and end-of-row logic decide, as before. The line is reported over the
full scan height (its extrapolation to y = 0), shifts 0.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .. import SCAN_SIZE
from .detection import RowDetection
from .scan import (
    _WIDE_BOTTOMS,
    _WIDE_TOPS,
    FULL_CONFIDENCE_CONTRAST,
    WIDE_STEP,
    WIDE_TRIGGER_CONTRAST,
    ScanParams,
    _grid_sums,
    prepare_mask,
    row_pixels,
    row_support,
)

#: the near field: the image rows from this fraction of H down to the bottom
NEAR_FROM = 0.5
#: the near-field line must be seen on this share of the near field's rows (within 3 px)
NEAR_MIN_SUPPORT = 0.8
#: upward trace of the row (``row_continues``): image rows per step, the window around the
#: predicted column [px], the longest run of rows without a row pixel (a gap in the row) [px]
TRACE_STEP = 4
TRACE_WINDOW = 10
TRACE_MAX_GAP = 40
#: a near-field row replaces the scan's own when that one's bottom lies farther than this from
#: the near-field row's (another row) only if the near-field one's bottom is nearer W/2 [px]
SAME_ROW_PX = 24.0


def trace_row(m: np.ndarray, x0: float, y0: int, slope: float, y_top: int,
              level: float = 0.5) -> float:
    """How far up the row through (x0, y0) with dx/dy ``slope`` goes in the prepared mask ``m``
    (at most to ``y_top``): the image row of its last traced point. Traced upward in steps of
    TRACE_STEP rows, each step the row-pixel run nearest the predicted column within
    TRACE_WINDOW px (the prediction follows the traced points, so the row may bend), ending at a
    gap of more than TRACE_MAX_GAP rows or at the image side."""
    rows = row_pixels(m, level) if level > 0 else (m >= 0.5).astype(np.float32)
    x, y, last_hit = float(x0), int(y0), int(y0)
    pts: list[tuple[float, float]] = [(float(y0), float(x0))]
    while y > y_top:
        y = max(y_top, y - TRACE_STEP)
        pred = x - slope * (last_hit - y)
        lo, hi = math.floor(pred - TRACE_WINDOW), math.ceil(pred + TRACE_WINDOW)
        lo, hi = max(0, lo), min(SCAN_SIZE - 1, hi)
        if lo > hi:
            break
        cols = np.flatnonzero(rows[y, lo:hi + 1] > 0)
        if cols.size == 0:
            if last_hit - y > TRACE_MAX_GAP:
                break
            continue
        # the run of row pixels nearest the prediction, its centre
        c = cols[np.argmin(np.abs(lo + cols - pred))]
        run = cols[np.abs(cols - c) <= 6]
        x_new = float(lo + run.mean())
        pts.append((float(y), x_new))
        x, last_hit = x_new, y
        if len(pts) >= 4:  # the row's local direction from its last traced points
            yy, xx = np.asarray(pts[-6:]).T
            slope = float(np.polyfit(yy, xx, 1)[0])
    return float(last_hit)


def row_continues(m: np.ndarray, x0: float, y0: int, slope: float, y_top: int,
                  level: float = 0.5) -> bool:
    """Whether the row through (x0, y0) goes on up to ``y_top`` (``trace_row``; a gap is
    allowed on the way, not at the end: a row that ends below y_top is the row's end in view)."""
    return trace_row(m, x0, y0, slope, y_top, level) <= y_top + 2 * TRACE_STEP


#: a near-field row whose row ends in view (``near_field_scan(end_in_view=True)``) must reach
#: this far above the near field's top [px]: most of the row ahead is in view
END_MIN_ABOVE = 50


def near_field_scan(mask: np.ndarray, params: ScanParams | None = None,
                    end_in_view: bool = False, prefer: float | None = None
                    ) -> tuple[float, float, float, float, float] | None:
    """The central row's straight line in the lower image half of a prepared mask: (top x at
    y = 0, bottom x at y = H - 1, line sum scaled to the full height, confidence, the image row
    up to which the row goes on) or None when no line there is seen on NEAR_MIN_SUPPORT of the
    rows or its row does not go on up to the top anchor band (``trace_row``); with
    ``end_in_view`` a row that ends in view is taken too when it reaches END_MIN_ABOVE px above
    the near field (the row's end far ahead: an acquisition by a camera that sees past a short
    row's end). ``prefer``: the bottom x of a row already found (the scan's weak row): unless
    the peak line nearest W/2 lies nearer W/2 than it, the peak line of that row (its bottom
    within SAME_ROW_PX + the grid step) is taken when there is one."""
    p = params or ScanParams()
    m = mask
    y0 = int(NEAR_FROM * SCAN_SIZE)
    y_top = p.band_height // 2
    level = p.mask_level if p.mask_level > 0 else 0.5
    if not end_in_view and not (m[y_top:y_top + 2 * TRACE_STEP + 1] >= level).any():
        return None  # no row reaches the top band (the rows end in view): nothing to trace
    rows = np.arange(y0, SCAN_SIZE, WIDE_STEP, dtype=np.int32)
    sums = _grid_sums(m, _WIDE_TOPS, _WIDE_BOTTOMS, rows)
    best = float(sums.max())
    if not best > 0:
        return None
    peak = (sums >= cv2.dilate(sums, np.ones((5, 5), np.uint8))) & (sums >= p.peak_score_ratio * best)
    ti, bi = np.nonzero(peak)
    if ti.size == 0:
        return None
    k = int(np.argmin(np.abs(_WIDE_BOTTOMS[bi] - SCAN_SIZE / 2)))
    if (prefer is not None and math.isfinite(prefer)
            and abs(_WIDE_BOTTOMS[bi[k]] - SCAN_SIZE / 2) >= abs(prefer - SCAN_SIZE / 2)):
        off = np.abs(_WIDE_BOTTOMS[bi] - prefer)
        if off.min() <= SAME_ROW_PX + WIDE_STEP:
            k = int(np.argmin(off))  # the row the scan found, fitted on its near part
    fine = np.arange(-WIDE_STEP, WIDE_STEP + 1, 1, dtype=np.float32)
    tops, bottoms = _WIDE_TOPS[ti[k]] + fine, _WIDE_BOTTOMS[bi[k]] + fine
    local = _grid_sums(m, tops, bottoms, np.arange(y0, SCAN_SIZE, 2, dtype=np.int32))
    i, j = np.unravel_index(int(np.argmax(local)), local.shape)
    top, bottom, score = float(tops[i]), float(bottoms[j]), float(local[i, j])
    support = row_support(m, top, bottom, y0, SCAN_SIZE)
    if support < NEAR_MIN_SUPPORT:
        return None
    slope = (bottom - top) / (SCAN_SIZE - 1)
    reach = trace_row(m, top + slope * y0, y0, slope, y_top, p.mask_level)
    if reach > y_top + 2 * TRACE_STEP and not (end_in_view and reach <= y0 - END_MIN_ABOVE):
        return None
    contrast = score - float(np.median(sums[ti[k]]))
    conf = float(np.clip(contrast / FULL_CONFIDENCE_CONTRAST, 0.0, 1.0))
    if p.full_support > 0:
        conf *= min(1.0, support / p.full_support)
    return top, bottom, score, conf, reach


def with_near_field(mask: np.ndarray, det: RowDetection, params: ScanParams | None = None,
                    tracking: bool = True) -> RowDetection:
    """The scan's row ``det``, or the near-field row (``near_field_scan``) where the scan found
    no row or only a weak one (confidence below the wide search's trigger) and the near-field
    row is stronger: the same row (bottoms within SAME_ROW_PX) or one whose bottom lies nearer
    W/2. While a row is ``tracking`` (followed) only where the rows go on up the image, or as
    the scan's own weak shifted row (the same row, its end in view: the scan's shifts and end
    of row are kept, only the line and its confidence are the near field's): the row's end in
    view stays the scan's and the end-of-row logic's. Without a track (an
    acquisition) also a row whose end is in view, far enough (END_MIN_ABOVE): reported shifted
    (shifts >= 1) with the end of row measured (the scan's, or where the traced row ends), so
    that its end is still seen coming."""
    p = params or ScanParams()
    weak = not det.valid or det.confidence < WIDE_TRIGGER_CONTRAST
    if not weak:
        return det
    m = prepare_mask(mask)
    # the scan's own weak row from a shifted band (the row's end in view) while a row is
    # followed: the triangle from the shifted anchor, placed at the image top, may cut a row
    # that leans or lies off the centre (paper Eq. 4: bottoms >= 0.4 H for anchors at or
    # left of 0.6 H), so its line scores a fraction of the row (heldout_camera_high: 50 against 300,
    # confidence 0.38). Its near-field line, the row's end in view, replaces it as the same row.
    ending = (tracking and det.valid and det.shifts in (1, 2) and math.isfinite(det.eor_raw))
    near = near_field_scan(m, p, end_in_view=not tracking or ending,
                           prefer=det.bottom_x if det.valid else None)
    if near is None:
        return det
    top, bottom, score, conf, reach = near
    end_in_view = reach > p.band_height // 2 + 2 * TRACE_STEP
    if det.valid:
        # the scan's weak row: replaced by a stronger line of the same row or by one whose
        # bottom lies nearer W/2 (the central row's definition; as by the wide search, a weak
        # central row is no reason to take a strong neighbour)
        same = abs(det.bottom_x - bottom) <= SAME_ROW_PX
        nearer = abs(bottom - SCAN_SIZE / 2) < abs(det.bottom_x - SCAN_SIZE / 2)
        if conf <= det.confidence or not (same or nearer):
            return det
        if tracking and end_in_view and not same:
            return det  # while following, a row whose end is in view only as the scan's own
    shifts, eor_raw = 0, math.nan
    if end_in_view:
        if det.shifts in (1, 2) and math.isfinite(det.eor_raw):
            shifts, eor_raw = det.shifts, det.eor_raw
        else:
            shifts = int(min(p.max_shifts, max(1, math.ceil(reach / p.band_height))))
            eor_raw = reach
        if shifts < 1:
            return det  # the scan may not shift (max_shifts 0): no way to report the end
    return RowDetection.from_points(top, 0.0, bottom, float(SCAN_SIZE - 1), shifts=shifts,
                                    eor_raw=eor_raw, anchor_score=det.anchor_score,
                                    line_score=score, confidence=conf)
