"""Ground-truth central crop row from a CRDLD label mask (docs/requirements.md "The epsilon score").

A label is one white line per crop row on black. The pipeline here:

1. Binarise in the 512x512 scan space (nearest-neighbour resize, threshold at 127; a 0/1 or
   boolean mask is accepted as is).
2. Separate the row lines: 8-connected components. A component whose pixels all lie within a
   few pixels of one straight line is one row. Lines that touch or merge (rows converging
   near the top of the frame, or near the side in rotated crops) form a thick or branched
   component; it is split by a sequential band-Hough fit: the straight band (half width
   ``band_half_width``) holding the most pixels is taken, refined by least squares, its
   pixels removed, and the search repeated on what is left. This works for any convergence
   direction, not just the top.
3. Pieces that belong to one row are joined again: a polyline row (curved rows are labelled as
   chained straight segments) split into segments that meet end to end in a similar
   direction (rows merging at an apex overlap along their direction instead), and collinear
   pieces of one line (from any component).
4. Each row gets a least-squares line. The fit is orthogonal (total) least squares on the
   pixel coordinates, so it also holds for near-horizontal rows in rotated crops; it is
   reported as x = a*y + b (y down).
5. The central row is the one whose intersection with the bottom edge y = H - 1 lies nearest
   W/2, among the lines whose labelled pixels reach the lower half of the image (all lines
   if none does: rotated crops). Truth: ``heading_error_deg`` = atan(a) in degrees (angle to the
   vertical, positive when the bottom end is right of the top end, as
   ``RowDetection.heading_error_deg``) and ``bottom_x``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from .. import SCAN_SIZE

__all__ = [
    "GTParams", "GroundTruthLine", "GroundTruthRow", "LabelError", "binarize_label",
    "central_row_from_label", "draw_ground_truth", "extract_lines", "load_label",
]


class LabelError(ValueError):
    """The label is unreadable, empty, or holds no usable crop-row line."""


@dataclass
class GTParams:
    size: int = SCAN_SIZE
    threshold: int = 127
    #: components smaller than this (pixels at 512x512) are JPEG specks or corner clippings
    min_area: int = 60
    #: a component is one straight line when the 99th percentile of its pixels' distance to
    #: the fitted line is at most this (an 8 px line has about 4-4.5)
    thin_residual: float = 6.5
    #: half width of the band a line collects pixels from while splitting a merged component
    band_half_width: float = 4.5
    #: segments shorter than this (px along the line) left over from splitting are dropped
    min_length: float = 30.0
    #: at most this many lines are peeled off one merged component (a CRDLD label holds up to
    #: about 12 rows; the bound only stops a degenerate blob from looping)
    max_split_lines: int = 32
    #: a peeled band is cut where its pixels leave a gap wider than this many band half widths
    #: along the line: the pieces beyond belong to other rows crossing the band
    run_gap_factor: float = 2.5
    #: Hough resolution for splitting (degrees)
    angle_step_deg: float = 0.5
    #: end-point gap (px) under which two pieces of one component may be one polyline row
    chain_gap: float = 48.0
    #: ... if their directions differ by less than this (a kinked row bends by up to ~30 deg;
    #: two rows converging towards the horizon meet at larger angles)
    chain_max_angle_deg: float = 40.0
    #: ... and the two lines lie within this share of chain_gap of each other at the joint
    chain_max_lateral_share: float = 1.0 / 3.0
    #: collinear merge: max angle difference (deg) and max distance (px) between the lines
    collinear_deg: float = 3.0
    collinear_dist: float = 4.0
    #: the central row is chosen among lines whose labelled pixels reach below this fraction of
    #: the height (short far-field pieces, e.g. the top of a kinked row, would otherwise win
    #: with a long extrapolation); all lines are used when none does
    min_reach: float = 0.5


@dataclass
class GroundTruthLine:
    """One crop-row line in scan space: centroid (cx, cy) and unit direction (dx, dy), dy >= 0."""

    cx: float
    cy: float
    dx: float
    dy: float
    n_pixels: int
    #: extent of the labelled pixels along the line: end points (x0, y0) -> (x1, y1), y0 <= y1
    x0: float
    y0: float
    x1: float
    y1: float
    height: int = SCAN_SIZE

    @property
    def a(self) -> float:
        """Slope dx/dy of x = a*y + b (inf for a horizontal line)."""
        return self.dx / self.dy if self.dy > 1e-12 else math.copysign(math.inf, self.dx)

    @property
    def b(self) -> float:
        return self.cx - self.a * self.cy if math.isfinite(self.a) else math.nan

    def x_at(self, y: float) -> float:
        a = self.a
        return self.cx + a * (y - self.cy) if math.isfinite(a) else math.nan

    @property
    def heading_error_deg(self) -> float:
        return math.degrees(math.atan2(self.dx, self.dy))

    @property
    def bottom_x(self) -> float:
        return self.x_at(self.height - 1)

    @property
    def top_x(self) -> float:
        return self.x_at(0.0)

    @property
    def length(self) -> float:
        return math.hypot(self.x1 - self.x0, self.y1 - self.y0)


@dataclass
class GroundTruthRow:
    """The central row of a label plus every row line found (for overlays)."""

    heading_error_deg: float
    bottom_x: float
    top_x: float
    a: float
    b: float
    central_index: int
    lines: list[GroundTruthLine] = field(default_factory=list)
    width: int = SCAN_SIZE
    height: int = SCAN_SIZE

    @property
    def central(self) -> GroundTruthLine:
        return self.lines[self.central_index]

    @property
    def lateral_offset_px(self) -> float:
        return self.bottom_x - self.width / 2.0


# --------------------------------------------------------------------------------------------
def load_label(path: str | Path) -> np.ndarray:
    """Read a label image from disk as a grayscale array; LabelError when unreadable."""
    path = Path(path)
    if not path.is_file():
        raise LabelError(f"label file not found: {path}")
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None or img.size == 0:
        raise LabelError(f"label file is not a readable image: {path}")
    return img


def binarize_label(label: np.ndarray, params: GTParams | None = None) -> np.ndarray:
    """Label (HxW or HxWxC, uint8 0-255, 0/1 or bool) -> uint8 0/1 mask of size x size."""
    p = params or GTParams()
    lab = np.asarray(label)
    if lab.size == 0 or lab.ndim not in (2, 3):
        raise LabelError(f"label must be a non-empty HxW or HxWxC array, got shape {lab.shape}")
    if lab.ndim == 3:
        lab = lab.max(axis=2)  # v1 labels: 3 identical channels
    if lab.dtype == bool:
        mask = lab.astype(np.uint8)
    else:
        lab = lab.astype(np.float32)
        thr = 0.5 if float(lab.max(initial=0.0)) <= 1.0 else float(p.threshold)
        mask = (lab > thr).astype(np.uint8)
    if mask.shape != (p.size, p.size):
        mask = cv2.resize(mask, (p.size, p.size), interpolation=cv2.INTER_NEAREST)
    return mask


def _tls(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthogonal least-squares line: centroid and unit direction (dy >= 0)."""
    c = pts.mean(axis=0)
    q = pts - c
    cov = q.T @ q
    _, v = np.linalg.eigh(cov)
    d = v[:, 1]
    if d[1] < 0 or (abs(d[1]) < 1e-12 and d[0] < 0):
        d = -d
    return c, d


def _perp(pts: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    q = pts - c
    return q[:, 0] * (-d[1]) + q[:, 1] * d[0]


def _make_line(pts: np.ndarray, height: int) -> GroundTruthLine:
    c, d = _tls(pts)
    t = (pts - c) @ d
    t0, t1 = float(t.min()), float(t.max())
    p0, p1 = c + t0 * d, c + t1 * d
    if p0[1] > p1[1]:
        p0, p1 = p1, p0
    return GroundTruthLine(cx=float(c[0]), cy=float(c[1]), dx=float(d[0]), dy=float(d[1]),
                           n_pixels=len(pts), x0=float(p0[0]), y0=float(p0[1]),
                           x1=float(p1[0]), y1=float(p1[1]), height=height)


def _best_band(pts: np.ndarray, p: GTParams, size: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Band-Hough: the straight band of half width band_half_width holding the most pixels."""
    phis = np.deg2rad(np.arange(0.0, 180.0, p.angle_step_deg))
    normals = np.stack([np.cos(phis), np.sin(phis)], axis=1)  # (A, 2)
    rmax = math.ceil(size * math.sqrt(2)) + 2
    nbins = 2 * rmax + 1
    rho = np.rint(pts.astype(np.float32) @ normals.T.astype(np.float32)).astype(np.int64) + rmax
    idx = rho + (np.arange(len(phis), dtype=np.int64) * nbins)[None, :]
    acc = np.bincount(idx.ravel(), minlength=len(phis) * nbins).reshape(len(phis), nbins)
    k = round(p.band_half_width)
    cs = np.cumsum(np.pad(acc, ((0, 0), (k + 1, k))), axis=1)
    band = cs[:, 2 * k + 1:] - cs[:, :-(2 * k + 1)]
    ai, ri = np.unravel_index(int(np.argmax(band)), band.shape)
    nrm = normals[ai]
    r = float(ri - rmax)
    c = nrm * r  # a point on the line
    d = np.array([-nrm[1], nrm[0]])
    if d[1] < 0:
        d = -d
    return c, d, int(band[ai, ri])


def _split_component(pts: np.ndarray, p: GTParams, size: int) -> list[np.ndarray]:
    """Sequentially peel straight bands off a merged component; returns pixel sets."""
    remaining = pts
    pieces: list[np.ndarray] = []
    min_pix = max(p.min_area, int(p.min_length * p.band_half_width))
    for _ in range(p.max_split_lines):
        if len(remaining) < min_pix:
            break
        c, d, count = _best_band(remaining, p, size)
        if count < min_pix:
            break
        inl = np.abs(_perp(remaining, c, d)) <= p.band_half_width
        for _ in range(3):  # refine the band with least squares on its pixels
            if inl.sum() < 2:
                break
            c, d = _tls(remaining[inl])
            new = np.abs(_perp(remaining, c, d)) <= p.band_half_width
            if np.array_equal(new, inl):
                break
            inl = new
        seg = remaining[inl]
        remaining = remaining[~inl]
        if len(seg) < 2:
            break
        # keep only the longest contiguous run along the band (drops bits of other lines)
        t = (seg - seg.mean(axis=0)) @ d
        order = np.argsort(t)
        gaps = np.diff(t[order])
        cuts = np.flatnonzero(gaps > p.run_gap_factor * p.band_half_width)
        bounds = np.concatenate([[0], cuts + 1, [len(seg)]])
        runs = [order[bounds[i]:bounds[i + 1]] for i in range(len(bounds) - 1)]
        main = max(runs, key=len)
        rest = [seg[r] for r in runs if r is not main]
        seg = seg[main]
        if rest:
            remaining = np.concatenate([remaining, *rest])
        tt = (seg - seg.mean(axis=0)) @ d
        if len(seg) >= min_pix and float(tt.max() - tt.min()) >= p.min_length:
            pieces.append(seg)
        elif len(seg) < min_pix:
            break
    return pieces


def _end_points(line: GroundTruthLine) -> np.ndarray:
    return np.array([[line.x0, line.y0], [line.x1, line.y1]])


def _chained(l1: GroundTruthLine, l2: GroundTruthLine, p: GTParams) -> bool:
    """Two pieces of one polyline row: similar direction (< chain_max_angle_deg apart), extents
    along that direction mostly disjoint (rows merging at an apex overlap instead) with a gap
    under chain_gap, and the two lines within chain_max_lateral_share * chain_gap of each other
    where they meet."""
    gap = p.chain_gap
    d1, d2 = np.array([l1.dx, l1.dy]), np.array([l2.dx, l2.dy])
    if float(d1 @ d2) < 0:
        d2 = -d2
    if float(d1 @ d2) < math.cos(math.radians(p.chain_max_angle_deg)):
        return False
    d = (d1 + d2) / np.linalg.norm(d1 + d2)
    e1, e2 = _end_points(l1) @ d, _end_points(l2) @ d
    a1, b1 = sorted(e1)
    a2, b2 = sorted(e2)
    overlap = min(b1, b2) - max(a1, a2)
    if overlap > 0.5 * min(b1 - a1, b2 - a2) or -overlap > gap:
        return False
    # lateral offset of the two lines at the joint
    t = 0.5 * (min(b1, b2) + max(a1, a2))
    nrm = np.array([-d[1], d[0]])

    def lateral(ln: GroundTruthLine) -> float:
        c, u = np.array([ln.cx, ln.cy]), np.array([ln.dx, ln.dy])
        if float(u @ d) < 0:
            u = -u
        k = (t - float(c @ d)) / float(u @ d)
        return float((c + k * u) @ nrm)

    return abs(lateral(l1) - lateral(l2)) <= p.chain_max_lateral_share * gap


def _collinear(l1: GroundTruthLine, l2: GroundTruthLine, p: GTParams) -> bool:
    cosang = abs(l1.dx * l2.dx + l1.dy * l2.dy)
    if cosang < math.cos(math.radians(p.collinear_deg)):
        return False
    d1 = abs((l2.cx - l1.cx) * (-l1.dy) + (l2.cy - l1.cy) * l1.dx)
    d2 = abs((l1.cx - l2.cx) * (-l2.dy) + (l1.cy - l2.cy) * l2.dx)
    return max(d1, d2) <= p.collinear_dist


def extract_lines(mask: np.ndarray, params: GTParams | None = None) -> list[GroundTruthLine]:
    """All crop-row lines of a binary scan-space mask (see the module docstring)."""
    p = params or GTParams()
    size = mask.shape[0]
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    ys, xs = np.nonzero(lab)
    comp = lab[ys, xs]
    order = np.argsort(comp, kind="stable")
    ys, xs, comp = ys[order], xs[order], comp[order]
    starts = np.searchsorted(comp, np.arange(1, n + 1))
    groups: list[tuple[int, np.ndarray]] = []  # (component id, pixels)
    for k in range(1, n):
        if stats[k, cv2.CC_STAT_AREA] < p.min_area:
            continue
        sl = slice(starts[k - 1], starts[k])
        pts = np.stack([xs[sl], ys[sl]], axis=1).astype(np.float64)
        c, d = _tls(pts)
        if np.percentile(np.abs(_perp(pts, c, d)), 99) <= p.thin_residual:
            groups.append((k, pts))
            continue
        pieces = _split_component(pts, p, size)
        # re-join polyline rows: pieces of one component chained end to end
        pieces = _join_pairs(pieces, size, lambda l1, l2: _chained(l1, l2, p))
        groups.extend((k, q) for q in pieces)
    # join collinear pieces of one row (a row drawn broken, or split into components)
    pixel_sets = _join_pairs([q for _, q in groups], size, lambda l1, l2: _collinear(l1, l2, p))
    return [_make_line(q, size) for q in pixel_sets]


def _join_pairs(pixel_sets: list[np.ndarray], size: int, joinable) -> list[np.ndarray]:
    """Merge the first pair of pixel sets whose lines are ``joinable`` (line, line -> bool), refit,
    and repeat until no pair is; the order of the sets is kept (a merged pair takes the first's
    place)."""
    pixel_sets = list(pixel_sets)
    while len(pixel_sets) > 1:
        lines = [_make_line(q, size) for q in pixel_sets]
        pair = next(((i, j) for i in range(len(lines)) for j in range(i + 1, len(lines))
                     if joinable(lines[i], lines[j])), None)
        if pair is None:
            break
        i, j = pair
        pixel_sets[i] = np.concatenate([pixel_sets[i], pixel_sets[j]])
        del pixel_sets[j]
    return pixel_sets


def central_row_from_label(label: np.ndarray, params: GTParams | None = None) -> GroundTruthRow:
    """Ground-truth central row of a label image (see the module docstring).

    Raises LabelError when the label holds no usable line.
    """
    p = params or GTParams()
    mask = binarize_label(label, p)
    if not mask.any():
        raise LabelError("label holds no white pixels (no crop-row line)")
    lines = extract_lines(mask, p)
    size = mask.shape[0]
    lines = [ln for ln in lines if math.isfinite(ln.bottom_x)]
    if not lines:
        raise LabelError(f"label holds no crop-row line (no white component of at least "
                         f"{p.min_area} px that is a line crossing the bottom edge's height)")
    lines.sort(key=lambda ln: ln.bottom_x)
    reach = np.array([ln.y1 >= p.min_reach * (size - 1) for ln in lines])
    if not reach.any():
        reach[:] = True
    dist = np.array([abs(ln.bottom_x - size / 2.0) for ln in lines])
    ci = int(np.argmin(np.where(reach, dist, np.inf)))
    c = lines[ci]
    return GroundTruthRow(heading_error_deg=c.heading_error_deg, bottom_x=c.bottom_x, top_x=c.top_x, a=c.a,
                          b=c.b, central_index=ci, lines=lines, width=size, height=size)


def draw_ground_truth(image: np.ndarray | None, gt: GroundTruthRow, det=None,
                      mask: np.ndarray | None = None) -> np.ndarray:
    """BGR overlay in scan space: all GT lines (yellow), central GT row (green, thick), the
    labelled segments' end points, and optionally a detection (red) and a mask tint (blue)."""
    size = gt.width
    if image is None:
        canvas = np.zeros((size, size, 3), np.uint8)
    else:
        canvas = np.asarray(image)
        if canvas.ndim == 2:
            canvas = cv2.cvtColor(canvas, cv2.COLOR_GRAY2BGR)
        canvas = cv2.resize(canvas, (size, size), interpolation=cv2.INTER_AREA).copy()
    if mask is not None:
        m = cv2.resize((np.asarray(mask) > 0).astype(np.uint8), (size, size),
                       interpolation=cv2.INTER_NEAREST).astype(bool)
        canvas[m] = (0.5 * canvas[m] + 0.5 * np.array([255, 80, 0])).astype(np.uint8)

    def seg(x0, y0, x1, y1, color, th):
        cv2.line(canvas, (round(x0), round(y0)), (round(x1), round(y1)),
                 color, th, cv2.LINE_AA)

    for i, ln in enumerate(gt.lines):
        col, th = ((0, 255, 0), 3) if i == gt.central_index else ((0, 220, 255), 1)
        if abs(ln.dy) > 1e-6:
            seg(ln.top_x, 0, ln.bottom_x, size - 1, col, th)
        cv2.circle(canvas, (round(ln.x0), round(ln.y0)), 4, (255, 0, 255), -1)
        cv2.circle(canvas, (round(ln.x1), round(ln.y1)), 4, (255, 0, 255), -1)
    if det is not None and getattr(det, "valid", False):
        seg(det.anchor_x, det.anchor_y, det.bottom_x, det.bottom_y, (0, 0, 255), 2)
    cv2.putText(canvas, f"GT th={gt.heading_error_deg:+.1f} x={gt.bottom_x:.0f}", (6, 18),
                cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 255, 0), 1, cv2.LINE_AA)
    if det is not None and getattr(det, "valid", False):
        cv2.putText(canvas, f"det th={det.heading_error_deg:+.1f} x={det.bottom_x:.0f}", (6, 36),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 255), 1, cv2.LINE_AA)
    return canvas
