"""Triangle scan (de Silva et al., Sec. IV-B) and end-of-row scan (Sec. IV-C) on a crop-row mask.

All coordinates are in the 512x512 scan space (x right, y down). Both scans are vectorised:
the anchor scan is a column sum, the line scan one gather of every candidate segment's pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .. import SCAN_SIZE
from ..params import ParamError, check, param
from .detection import RowDetection

#: A when every anchor band fails [px]: the authors' public tool falls back to this column (it
#: scans anchors over x in [100, 350] of 512); kept so that the paper's scan is reproduced.
PAPER_FALLBACK_ANCHOR = 277.0
#: Line contrast (best line sum minus the median candidate's) that counts as full confidence:
#: a quarter of the image height, i.e. a line of a 0/1 mask that is solid over H/4 more rows
#: than a typical candidate through the triangle ROI [mask px].
FULL_CONFIDENCE_CONTRAST = SCAN_SIZE / 4.0
#: Probability at which a row pixel counts as seen, and the half-width of the band around the
#: row in which it is looked for [px] (confidence support term).
SUPPORT_LEVEL = 0.5
SUPPORT_HALF_WIDTH = 3
#: Confidence factor of a row scanned from the fallback anchor (no band held an anchor, so A is
#: a guess): half of what the same line would score from a found anchor.
FALLBACK_CONFIDENCE_FACTOR = 0.5


@dataclass(frozen=True)
class ScanParams:
    """Triangle-scan parameters; defaults are the paper's (fractions are of W or H)."""

    roi_scale: float = param(0.2, "anchor ROI height s (h = s * H)", "fraction of H",
                             lo=0.0, hi=1.0 / 3.0, lo_open=True)
    anchor_x_min: float = param(0.2, "anchor columns start", "fraction of W", lo=0.0, hi=1.0)
    anchor_x_max: float = param(0.7, "anchor columns end", "fraction of W", lo=0.0, hi=1.0)
    anchor_threshold: float = param(
        40.0, "minimum best anchor column sum for a valid anchor", "mask px of a 0/1 mask",
        lo=0.0, tunable=True)
    max_shifts: int = param(2, "anchor ROI shifts down by h at most this often (n_max)",
                            "count", lo=0, hi=2)
    fallback_anchor: float | None = param(
        PAPER_FALLBACK_ANCHOR, "A when every band fails; None: report an invalid row", "px",
        lo=0.0, hi=float(SCAN_SIZE), hi_open=True, kind=float, optional=True)
    fallback_valid: bool = param(
        False, "True: the paper's scoring convention, the fallback row (shifts = 3) counts as a "
        "detection; False: it is never valid (nothing may steer by a row no band held)", "")
    min_confidence: float = param(0.02, "below this line contrast (the confidence without the "
                                        "support term) the mask holds no row structure: invalid",
                                  "-", lo=0.0, hi=1.0, tunable=True)
    eor_method: str = param(
        "edge", "end-of-row row: 'edge' (first row reaching half the band's largest row sum; "
        "measured better by `croprow bench --stage eor`) or 'argmax' (the paper)", "",
        choices=("edge", "argmax"))
    refine_px: float = param(0.0, "refit the row to the mask pixels within this band "
                                  "(weighted least squares); 0 = the paper's scan", "px", lo=0.0,
                             tunable=True)
    anchor_peaks: int = param(
        1, "1 = the paper's argmax anchor; k > 1 = also the next k - 1 anchor peaks: a peak's "
        "line replaces the scan's row when its bottom point lies nearer W/2 by at least "
        "peak_min_distance and it scores >= peak_score_ratio of the best (a neighbour that "
        "wins the argmax, the central row bent or slanted through the band; the nodes: 2)",
        "count", lo=1)
    peak_min_distance: int = param(12, "anchor peaks closer than this are one peak", "px", lo=1)
    peak_score_ratio: float = param(0.6, "a peak's line must score at least this share of the "
                                         "best line", "-", lo=0.0, hi=1.0, lo_open=True)
    mask_level: float = param(
        0.5, "a pixel counts as row for the anchor (validity; position by the row pixels' "
             "values, a flank rising to the anchor columns' border is none) and the end-of-row "
             "scan when the mask reaches this (a network's faded probabilities beyond a row's "
             "end are no row); 0 = the raw mask values (the first release)", "-", lo=0.0, hi=1.0)
    wide_search: bool = param(
        False, "rows too tilted for the anchor scan (a large heading to the row, |top - bottom| "
               "> 0.2 W): when the scan finds no row, only a weak one (line contrast < 0.5) or "
               "one cut by the triangle's edge, search straight lines over the whole image and "
               "take the full-height one (seen on >= 60 % of the rows and of the top band's) "
               "whose bottom lies nearest W/2; False = the paper's scan", "")
    full_support: float = param(
        0.5, "confidence = line contrast x min(1, support / full_support); support: the share of "
             "the image rows below the anchor band where the mask shows the row (>= 0.5 within "
             "3 px); 0 = contrast only (the first release)", "-", lo=0.0, hi=1.0)

    def __post_init__(self):
        check(self)
        if not self.anchor_x_min < self.anchor_x_max:
            raise ParamError("anchor_x_max", f"must be > anchor_x_min ({self.anchor_x_min}), "
                                             f"got {self.anchor_x_max}")

    @property
    def band_height(self) -> int:
        return int(self.roi_scale * SCAN_SIZE)


#: No anchor band held a valid anchor (every shift failed): the rows ahead have ended.
SHIFTS_ALL_FAILED = 3


def prepare_mask(mask: np.ndarray) -> np.ndarray:
    """Return a 512x512 float32 mask in [0, 1] from any binary, 0-255 or probability mask.

    NaN and -inf become 0, +inf 1; 3-channel masks are averaged; other sizes are resized (nearest for
    integer masks, bilinear for probabilities). A mask that already is one is returned as it is,
    not copied (the scan only reads it). Raises ValueError on an unusable array.
    """
    m = np.asarray(mask)
    if m.dtype == np.float32 and m.shape == (SCAN_SIZE, SCAN_SIZE) and m.flags.c_contiguous:
        # Already prepared (the segmenter's output, or a mask prepared once and handed on): no
        # copy, two reductions instead of three passes. A NaN fails both comparisons.
        if m.min() >= 0.0 and m.max() <= 1.0:
            return m
    if m.size == 0:
        raise ValueError("mask is empty")
    if m.ndim == 3 and m.shape[2] in (1, 3, 4):
        m = m[..., :3].mean(axis=2) if m.shape[2] > 1 else m[..., 0]
    if m.ndim != 2:
        raise ValueError(f"mask must be HxW (or HxWxC), got shape {m.shape}")
    if m.dtype == np.bool_:
        m = m.view(np.uint8)
    integer = np.issubdtype(m.dtype, np.integer)
    if integer:
        peak = int(m.max())
        scale = 1.0 if peak <= 1 else (255.0 if peak <= 255 else 65535.0)
        m = m.astype(np.float32)
        if scale != 1.0:
            m *= np.float32(1.0 / scale)
        np.clip(m, 0.0, 1.0, out=m)
    else:
        m = np.fmax(m.astype(np.float32, copy=False), np.float32(0.0))  # NaN -> 0 (copies)
        peak = float(m.max())
        if 1.0 < peak < math.inf:
            m *= np.float32(1.0 / (65535.0 if peak > 255.0 else 255.0))
        np.fmin(m, np.float32(1.0), out=m)
    if m.shape != (SCAN_SIZE, SCAN_SIZE):
        interp = cv2.INTER_NEAREST if integer else cv2.INTER_LINEAR
        m = cv2.resize(m, (SCAN_SIZE, SCAN_SIZE), interpolation=interp)
    return np.ascontiguousarray(m, dtype=np.float32)


_ROWS = np.arange(SCAN_SIZE, dtype=np.float32)
_ROW_IDX = np.arange(SCAN_SIZE, dtype=np.int32)
_ROW_BASE = _ROW_IDX * SCAN_SIZE


def _line_offsets() -> np.ndarray:
    """Flat-index table of the scan's segments: row d + H - 1 holds, for a segment whose bottom lies
    d px right of its top, y * W + round(d * y / (H - 1)) for each image row y (integer rounding,
    half up). One gather of its rows replaces the per-candidate arithmetic (2 MB, built once)."""
    n = SCAN_SIZE - 1
    d = np.arange(-n, n + 1, dtype=np.int64)[:, None]
    off = np.floor_divide(2 * d * _ROW_IDX[None, :] + n, 2 * n) + _ROW_BASE[None, :]
    return off.astype(np.int32)


_LINE_OFFSETS = _line_offsets()


def _line_sums(mask: np.ndarray, ax: int, px: np.ndarray) -> np.ndarray:
    """Sum of mask pixels on each segment (ax, 0) -> (px_i, H-1), one sample per image row.

    Integer arithmetic: x(y) = ax + round((px - ax) * y / (H - 1)).
    """
    n = SCAN_SIZE - 1
    ax = int(ax)
    px = px.astype(np.int64)
    flat = mask.ravel()
    if 0 <= ax <= n and px.size and 0 <= px.min() and px.max() <= n:
        # both ends in the image: every sample lies between them, no clipping (the fast path)
        return flat[ax:].take(_LINE_OFFSETS[px - ax + n]).sum(axis=1)
    dx = (px - ax)[:, None] * _ROW_IDX[None, :]
    xs = ax + np.floor_divide(2 * dx + n, 2 * n)
    np.clip(xs, 0, n, out=xs)
    xs += _ROW_BASE
    return flat.take(xs).sum(axis=1)


def _plateau_argmax(values: np.ndarray) -> float:
    """Index of the maximum; on a plateau of equal maxima (a thick line), the plateau's centre.

    np.argmax alone returns the plateau's first index, which biases every thick mask line by
    half its width to the left.
    """
    return _plateau_centre(values, int(np.argmax(values)), len(values))


def _peaks(values: np.ndarray, k: int, min_distance: int, floor: float) -> list[float]:
    """Up to k plateau-centred local maxima >= floor, strongest first, >= min_distance apart."""
    order = np.argsort(-values, kind="stable")
    chosen: list[float] = []
    for i in order[: 8 * k + 8]:
        if values[i] < floor or len(chosen) == k:
            break
        centre = _plateau_centre(values, int(i), min_distance)
        if all(abs(centre - c) >= min_distance for c in chosen):
            chosen.append(centre)
    return chosen


def _other_peaks(col: np.ndarray, first: float, p: ScanParams) -> list[float]:
    """The anchor peaks after the argmax ``first``, for ``anchor_peaks`` > 1: local maxima of
    the band's column profile at least ``peak_min_distance`` from it and from each other, that
    can hold ``anchor_threshold`` row pixels (with ``mask_level`` each row pixel adds at least
    that much to the profile: the band's validity, the anchor score, counts them)."""
    floor = max(p.anchor_threshold * (p.mask_level if p.mask_level > 0 else 1.0), 1e-6)
    peaks = _peaks(col, p.anchor_peaks, p.peak_min_distance, floor)
    return [a for a in peaks if abs(a - first) >= p.peak_min_distance][: p.anchor_peaks - 1]


def _plateau_centre(values: np.ndarray, i: int, reach: int) -> float:
    """Centre of the plateau of samples equal to ``values[i]`` around ``i``, at most ``reach`` away.

    Only ``i``'s own plateau: the largest value of a window around it may be a peak chosen
    before (a second peak ``reach`` away would then be reported as the first one again).
    """
    level = float(values[i])
    tol = 1e-6 * max(abs(level), 1.0)
    lo, hi = i, i
    while lo > max(0, i - reach) and abs(float(values[lo - 1]) - level) <= tol:
        lo -= 1
    while hi < min(len(values) - 1, i + reach) and abs(float(values[hi + 1]) - level) <= tol:
        hi += 1
    return 0.5 * (lo + hi)


def candidate_range(ax: float) -> tuple[int, int]:
    """Bottom-edge candidates [B, C] of the triangle ROI (paper Eq. 4)."""
    H = SCAN_SIZE
    b = 0.4 * H if ax <= 0.6 * H else ax - 0.2 * H
    c = 0.9 * H if ax >= 0.7 * H else ax + 0.2 * H
    lo, hi = math.ceil(b), math.floor(c)
    return lo, max(lo, min(hi, H - 1))


#: An end-of-row band whose rows all hold fewer row pixels than this holds no row [mask px].
EOR_MIN_ROW_PX = 2.0


def row_pixels(mask: np.ndarray, level: float) -> np.ndarray:
    """The mask as row pixels: 1 where it reaches ``level`` (0: the mask's own values)."""
    return (mask >= level).astype(np.float32) if level > 0 else mask


def eor_scan(mask: np.ndarray, shifts: int, params: ScanParams) -> float:
    """End-of-row image row in the band [(n-1)h, nh] above the shifted anchor ROI.

    The row sums count row pixels (``mask_level``). A band without any row pixel means the
    row ends below it (the anchor band under it failed too, or held only the row's last part):
    the band's bottom row is reported, not its top (which would read as an end far ahead).
    """
    h = params.band_height
    y0, y1 = (shifts - 1) * h, min(shifts * h, SCAN_SIZE)
    sums = row_pixels(mask[y0:y1], params.mask_level).sum(axis=1)
    if sums.max() < EOR_MIN_ROW_PX:
        return float(y1)
    if params.eor_method == "edge":
        return float(y0 + int(np.argmax(sums >= 0.5 * sums.max())))
    return float(y0 + int(np.argmax(sums)))


def _refine(mask: np.ndarray, ax: float, bx: float, half_width: float) -> tuple[float, float] | None:
    """Weighted least-squares refit x = a*y + b of the mask pixels near the scanned row."""
    r = math.ceil(half_width)
    offsets = np.arange(-r, r + 1, dtype=np.float32)
    for _ in range(2):
        centre = ax + (bx - ax) * _ROWS / (SCAN_SIZE - 1)
        cols = np.rint(centre)[:, None] + offsets[None, :]
        inside = (cols >= 0) & (cols < SCAN_SIZE)
        idx = np.clip(cols, 0, SCAN_SIZE - 1).astype(np.int32)
        idx += _ROW_BASE[:, None]
        w = mask.ravel().take(idx) * inside
        row_w = w.sum(axis=1)
        keep = row_w > 1e-3
        if keep.sum() < SCAN_SIZE // 8:
            return None
        wk = row_w[keep].astype(np.float64)
        x_c = (w * cols).sum(axis=1)[keep] / wk
        y = _ROWS[keep].astype(np.float64)
        # weighted least squares x = a*y + b, each row weighted by its mask mass (closed form)
        sw = wk.sum()
        ym, xm = (wk * y).sum() / sw, (wk * x_c).sum() / sw
        dy = y - ym
        syy = (wk * dy * dy).sum()
        if syy <= 0.0:
            return None
        a = float((wk * dy * (x_c - xm)).sum() / syy)
        b = xm - a * ym
        ax, bx = float(b), float(a * (SCAN_SIZE - 1) + b)
    return ax, bx


def row_support(mask: np.ndarray, top: float, bottom: float, y0: int = 0,
                y1: int = SCAN_SIZE) -> float:
    """Share of the image rows y0..y1-1 where the mask reaches SUPPORT_LEVEL within
    SUPPORT_HALF_WIDTH px of the line (top, 0) -> (bottom, H-1)."""
    ys = _ROW_IDX[y0:y1]
    if ys.size == 0:
        return 0.0
    xs = np.rint(top + (bottom - top) * _ROWS[y0:y1] / (SCAN_SIZE - 1)).astype(np.int64)
    cols = xs[:, None] + np.arange(-SUPPORT_HALF_WIDTH, SUPPORT_HALF_WIDTH + 1)[None, :]
    inside = (cols >= 0) & (cols < SCAN_SIZE)
    np.clip(cols, 0, SCAN_SIZE - 1, out=cols)
    cols += _ROW_BASE[y0:y1, None]
    vals = mask.ravel().take(cols) * inside
    return float((vals.max(axis=1) >= SUPPORT_LEVEL).mean())


def _at_range_edge(anchor: float, bottom: float) -> bool:
    """The best bottom point lies on an edge of the triangle ROI that is not the image's side:
    the row probably runs on beyond it (too tilted for the triangle)."""
    lo, hi = candidate_range(anchor)
    return (bottom - lo <= 1.0 and lo > 0) or (hi - bottom <= 1.0 and hi < SCAN_SIZE - 1)


def line_confidence(m: np.ndarray, top: float, bottom: float, shifts: int,
                    params: ScanParams) -> float:
    """The scan's reported confidence of a given line (top at y = 0, bottom at y = H - 1) in a
    prepared mask: its line contrast against the triangle ROI's candidates from the same top,
    times the support term (for a row found otherwise, e.g. by the row tracker near its track)."""
    return line_confidences(m, top, bottom, shifts, params)[1]


def line_confidences(m: np.ndarray, top: float, bottom: float, shifts: int,
                     params: ScanParams) -> tuple[float, float]:
    """(line contrast, reported confidence) of a given line: the contrast alone is what the
    scan's validity rule (``min_confidence``) judges, the confidence adds the support term."""
    lo, hi = candidate_range(top)
    cand = np.arange(lo, hi + 1, dtype=np.int32)
    anchor = int(np.clip(round(top), 0, SCAN_SIZE - 1))
    sums = _line_sums(m, anchor, cand)
    own = float(_line_sums(m, anchor, np.array([int(np.clip(round(bottom), 0, SCAN_SIZE - 1))],
                                                np.int32))[0])
    contrast = float(np.clip((own - float(np.median(sums))) / FULL_CONFIDENCE_CONTRAST, 0.0, 1.0))
    conf = contrast
    if params.full_support > 0 and conf > 0:
        y0 = min(shifts, params.max_shifts) * params.band_height
        conf *= min(1.0, row_support(m, top, bottom, y0) / params.full_support)
    return contrast, conf


def _line_scan(m: np.ndarray, anchor: float) -> tuple[float, float, float, float]:
    """Best bottom point P_r for an anchor: (A.x, P_r.x, line sum, confidence in [0, 1])."""
    lo, hi = candidate_range(anchor)
    cand = np.arange(lo, hi + 1, dtype=np.int32)
    sums = _line_sums(m, round(anchor), cand)
    line_score = float(sums.max())
    contrast = line_score - float(np.median(sums))
    confidence = float(np.clip(contrast / FULL_CONFIDENCE_CONTRAST, 0.0, 1.0))
    return anchor, float(lo + _plateau_argmax(sums)), line_score, confidence


#: Wide search (``ScanParams.wide_search``): it runs when the scan's line contrast is below
#: this; grid of line tops (x at y = 0, beyond the image sides too) and bottoms (y = H - 1) and
#: the image rows summed [px]; a wide row must be seen on this share of the image rows and of
#: the rows of the top anchor band (a full-height row: rows whose end is in view are no
#: acquisition).
WIDE_TRIGGER_CONTRAST = 0.5
WIDE_STEP = 8
_WIDE_TOPS = np.arange(-SCAN_SIZE // 2, SCAN_SIZE + SCAN_SIZE // 2, WIDE_STEP, dtype=np.float32)
_WIDE_BOTTOMS = np.arange(0, SCAN_SIZE, WIDE_STEP, dtype=np.float32)
_WIDE_ROWS = np.arange(0, SCAN_SIZE, WIDE_STEP, dtype=np.int32)
WIDE_MIN_SUPPORT = 0.6


def _grid_sums(m: np.ndarray, tops: np.ndarray, bottoms: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Line sums (tops x bottoms) over ``rows``, scaled to the full height. Samples beyond the
    image's sides count 0 (a zero-padded copy of the rows, one flat gather)."""
    t = (rows / (SCAN_SIZE - 1)).astype(np.float32)
    xs = bottoms[None, :, None] * t[None, None, :] + tops[:, None, None] * (1 - t)[None, None, :]
    np.rint(xs, out=xs)
    pad = SCAN_SIZE
    np.clip(xs, -pad, SCAN_SIZE - 1 + pad, out=xs)   # beyond the padding: a zero sample still
    xi = xs.astype(np.int32)
    width = SCAN_SIZE + 2 * pad
    padded = np.zeros((len(rows), width), np.float32)
    padded[:, pad:pad + SCAN_SIZE] = m[rows]
    xi += (np.arange(len(rows), dtype=np.int32) * width + pad)[None, None, :]
    return padded.ravel().take(xi).sum(axis=2) * (SCAN_SIZE / len(rows))


def wide_scan(m: np.ndarray, p: ScanParams) -> tuple[float, float, float, float] | None:
    """The central full-height row among all straight lines: (top, bottom, line sum, contrast
    confidence), or None. Lines are the local maxima of the line sums over a grid of tops and
    bottoms that reach ``peak_score_ratio`` of the best; the one whose bottom lies nearest W/2
    (the ground truth's central row) is refined on a 1 px grid and must be seen on
    WIDE_MIN_SUPPORT of the image rows and of the top band's rows."""
    sums = _grid_sums(m, _WIDE_TOPS, _WIDE_BOTTOMS, _WIDE_ROWS)
    best = float(sums.max())
    if best <= 0:
        return None
    peak = (sums >= cv2.dilate(sums, np.ones((5, 5), np.uint8))) & (sums >= p.peak_score_ratio * best)
    ti, bi = np.nonzero(peak)
    k = int(np.argmin(np.abs(_WIDE_BOTTOMS[bi] - SCAN_SIZE / 2)))
    fine = np.arange(-WIDE_STEP, WIDE_STEP + 1, 1, dtype=np.float32)
    tops, bottoms = _WIDE_TOPS[ti[k]] + fine, _WIDE_BOTTOMS[bi[k]] + fine
    local = _grid_sums(m, tops, bottoms, _ROW_IDX[::2])
    i, j = np.unravel_index(int(np.argmax(local)), local.shape)
    top, bottom, score = float(tops[i]), float(bottoms[j]), float(local[i, j])
    h = p.band_height
    if (row_support(m, top, bottom) < WIDE_MIN_SUPPORT
            or row_support(m, top, bottom, 0, h) < WIDE_MIN_SUPPORT):
        return None
    contrast = score - float(np.median(sums[ti[k]]))
    return top, bottom, score, float(np.clip(contrast / FULL_CONFIDENCE_CONTRAST, 0.0, 1.0))


def _border_slopes(col: np.ndarray) -> tuple[int, int]:
    """[lo, hi) of a column profile without the runs that rise towards its two ends: a profile
    that is largest at the band's border is the flank of a row centred outside the anchor
    columns (a neighbour), not an anchor."""
    n = col.size
    lo, hi = 0, n - 1
    while lo < n - 1 and col[lo] >= col[lo + 1]:
        lo += 1
    while hi > lo and col[hi] >= col[hi - 1]:
        hi -= 1
    return lo, hi + 1


def _anchor_columns(band: np.ndarray, level: float) -> tuple[np.ndarray, float]:
    """Column profile of an anchor band (its argmax is A) and the anchor score (its validity).

    With ``level`` > 0 the score is the row pixels' largest count per column (the paper's 0/1
    mask) and the profile sums the mask values of the row pixels only, both without the flanks
    that rise towards the band's borders (``_border_slopes``, zeroed): a neighbour's faded
    probabilities below ``level`` or its flank at the border cannot win A, while the values keep
    A at the row's centre (counts of a thick row tie over its width). 0: the paper's column sums
    of the mask values."""
    if level <= 0:
        col = band.sum(axis=0)
        return col, float(col.max())
    row = band >= level
    col = (band * row).sum(axis=0)
    lo, hi = _border_slopes(col)
    col[:lo] = 0.0
    col[hi:] = 0.0
    return col, float(row[:, lo:hi].sum(axis=0).max()) if hi > lo else 0.0


def _more_central_row(row: tuple[float, float, float, float],
                      others: list[tuple[float, float, float, float]],
                      p: ScanParams) -> tuple[float, float, float, float]:
    """``anchor_peaks`` > 1: the scan's row (the argmax anchor's line, or the wide search's)
    or, in its place, the line of another anchor peak whose bottom lies nearer W/2 by at least
    ``peak_min_distance`` (another row, not the same row's other fit) and that scores at least
    ``peak_score_ratio`` of the best line. The argmax takes the band's strongest column, which
    a neighbour wins when the central row bends or slants through the band; the bottom point
    nearest W/2 defines the central row (the ground truth's, and the wide search's)."""
    best = max([row[2]] + [o[2] for o in others])
    strong = math.isfinite(row[0]) and row[2] >= p.peak_score_ratio * best
    off = abs(row[1] - SCAN_SIZE / 2) if strong else math.inf
    for o in sorted(others, key=lambda o: abs(o[1] - SCAN_SIZE / 2)):
        if o[2] >= p.peak_score_ratio * best and abs(o[1] - SCAN_SIZE / 2) <= off - p.peak_min_distance:
            return o
    return row


def triangle_scan(mask: np.ndarray, params: ScanParams | None = None) -> RowDetection:
    """Find the central crop row in a mask: anchor scan, line scan and (if shifted) EOR scan."""
    p = params or ScanParams()
    m = prepare_mask(mask)
    h = p.band_height
    x0, x1 = round(p.anchor_x_min * SCAN_SIZE), round(p.anchor_x_max * SCAN_SIZE)

    shifts, anchors, anchor_score = 0, [], 0.0
    for n in range(p.max_shifts + 1):
        col, anchor_score = _anchor_columns(m[n * h:(n + 1) * h, x0:x1], p.mask_level)
        shifts = n
        if anchor_score >= p.anchor_threshold and anchor_score > 0:
            anchors = [float(x0 + _plateau_argmax(col))]
            if p.anchor_peaks > 1:
                anchors += [x0 + a for a in _other_peaks(col, anchors[0] - x0, p)]
            break
    if not anchors:
        shifts = SHIFTS_ALL_FAILED
        if p.fallback_anchor is not None:
            anchors = [float(p.fallback_anchor)]

    top = bottom = math.nan
    line_score = confidence = 0.0
    others: list[tuple[float, float, float, float]] = []
    if anchors:
        # (top, bottom, line score, confidence): the argmax anchor's line, the paper's row
        top, bottom, line_score, confidence = _line_scan(m, anchors[0])
        others = [_line_scan(m, a) for a in anchors[1:]]
        if shifts == SHIFTS_ALL_FAILED:
            confidence *= FALLBACK_CONFIDENCE_FACTOR
    eor_raw = eor_scan(m, shifts, p) if shifts >= 1 else math.nan
    if p.wide_search and (shifts == SHIFTS_ALL_FAILED or confidence < WIDE_TRIGGER_CONTRAST
                          or _at_range_edge(top, bottom)):
        wide = wide_scan(m, p)
        cut = _at_range_edge(top, bottom)
        # the scan's own full-height row (band 0), found and not cut by the triangle: a
        # full-height line as the wide search's, so that one replaces it only when its bottom
        # is nearer W/2 (the central row's definition): a weak central row is no reason to take
        # a strong neighbour. A row from a shifted band (its top out of the anchor columns, as a
        # row seen at a large heading, or the row's end in view) is no such line.
        own = (math.isfinite(top) and shifts == 0 and not cut
               and confidence >= p.min_confidence)
        # a full-height row the anchor scan missed (a weak line or one cut by the triangle)
        if wide is not None and (wide[3] > confidence or (cut and wide[2] > line_score)) and not (
                own and abs(bottom - SCAN_SIZE / 2) <= abs(wide[1] - SCAN_SIZE / 2)):
            top, bottom, line_score, confidence = wide
            shifts, eor_raw = 0, math.nan
    if others:
        top, bottom, line_score, confidence = _more_central_row(
            (top, bottom, line_score, confidence), others, p)
    if not math.isfinite(top):
        det = RowDetection.invalid(shifts=shifts, anchor_score=anchor_score)
        det.eor_raw = eor_raw
        return det

    if p.refine_px > 0:
        refined = _refine(m, top, bottom, p.refine_px)
        if refined is not None:
            top, bottom = refined
    contrast_confidence = confidence  # validity: the scan found a line (as the first release)
    if p.full_support > 0 and confidence > 0:  # reported confidence: how far to trust it
        support = row_support(m, top, bottom, min(shifts, p.max_shifts) * h)
        confidence *= min(1.0, support / p.full_support)
    if line_score <= 0 or contrast_confidence < p.min_confidence:
        det = RowDetection.invalid(shifts=shifts, anchor_score=anchor_score)
        det.line_score, det.confidence, det.eor_raw = line_score, confidence, eor_raw
        return det
    if shifts == SHIFTS_ALL_FAILED and not p.fallback_valid:
        # No band held a row: the line from the guessed anchor is no row to steer by on its own.
        # It is kept as the frame's raw line: a row tracker may accept it as the lower part of
        # the row it has been following (the row ends ahead), nothing else does.
        det = RowDetection.invalid(shifts=shifts, anchor_score=anchor_score)
        det.line_score, det.confidence, det.eor_raw = line_score, confidence, eor_raw
        det.raw_anchor_x, det.raw_bottom_x = top, bottom
        return det
    return RowDetection.from_points(top, 0.0, bottom, float(SCAN_SIZE - 1), shifts=shifts,
                                    eor_raw=eor_raw, anchor_score=anchor_score,
                                    line_score=line_score, confidence=confidence)
