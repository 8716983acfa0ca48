"""Colour-based baseline after Ahmadi et al., "Towards autonomous crop-agnostic visual
navigation in arable fields" (arXiv 2109.11936); docs/requirements.md "Baseline" [V-A].

Not the authors' code: a re-implementation of the same stages, with the same output type as
the triangle scan so that both are scored by one metric.

1. Resize to 512x512 (scan space).
2. Excess green ExG = 2g - r - b on normalised chromaticity (r = R/(R+G+B), ...), which makes
   it robust to brightness and shadows; mapped linearly from [-1, 2] to [0, 255].
   ``ExGParams.chromatic = False`` uses raw 2G - R - B instead (clipped to 0..255).
3. Gaussian blur, Otsu threshold, morphological opening (specks) and closing (leaf gaps).
4. Plant centres: connected components of the mask (equivalent to external contours), each
   cut into horizontal strips of ``strip_height`` px so a continuous row gives one centre
   per strip; a centre is the centroid of its strip's pixels, weighted by pixel count.
5. Rows: a Hough vote over lines x = xb + a*(y - 511) (xb: bottom x, a: slope) by the
   weighted centres; the strongest line is refined by weighted least squares on its inlier
   centres (|dx| <= ``inlier_px``), its centres removed, and the search repeated.
   (A vanishing-point constrained regrouping was tried and measured worse on the fixture
   images, so rows are fitted independently.)
6. Central row: the row with enough support whose bottom intersection lies nearest W/2.
   ``RowDetection.invalid()`` when no row is found.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .. import SCAN_SIZE
from .detection import RowDetection

__all__ = [
    "ExGDebug",
    "ExGParams",
    "ExGRow",
    "detect_exg",
    "exg_image",
    "exg_mask",
    "fit_rows",
    "plant_centres",
]


@dataclass
class ExGParams:
    size: int = SCAN_SIZE
    chromatic: bool = True
    blur_ksize: int = 5
    open_ksize: int = 3
    close_ksize: int = 7
    #: components smaller than this (px) are ignored
    min_area: int = 20
    strip_height: int = 16
    #: a strip needs this many mask pixels to give a centre
    min_strip_pixels: int = 8
    #: slope range and step of the Hough vote (dx/dy)
    slope_max: float = 2.5
    slope_step: float = 0.02
    #: bottom-x bin (px) and inlier distance (px) of a centre from a row line
    bin_px: float = 4.0
    inlier_px: float = 14.0
    max_rows: int = 12
    #: a row needs this many centres, spanning this share of the height
    min_row_centres: int = 4
    min_row_span: float = 0.25
    #: Otsu can pick a threshold in pure soil noise when there is no vegetation: a mask
    #: covering more than this share of the image is rejected
    max_mask_share: float = 0.6


@dataclass
class ExGRow:
    a: float  # x = a*y + b
    b: float
    support: float  # summed weight of its centres
    n_centres: int
    y_span: float

    def x_at(self, y: float) -> float:
        return self.a * y + self.b


@dataclass
class ExGDebug:
    mask: np.ndarray
    centres: np.ndarray  # (n, 3): x, y, weight
    rows: list[ExGRow] = field(default_factory=list)
    central: int = -1


def _check_image(bgr: np.ndarray) -> np.ndarray:
    img = np.asarray(bgr)
    if img.size == 0:
        raise ValueError("empty image")
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"expected an HxWx3 BGR image, got shape {img.shape}")
    if img.dtype != np.uint8:
        img = np.clip(img, 0, 255).astype(np.uint8)
    return img


def exg_image(bgr: np.ndarray, params: ExGParams | None = None) -> np.ndarray:
    """Excess-green image (uint8, size x size) of a BGR image."""
    p = params or ExGParams()
    img = _check_image(bgr)
    if img.shape[:2] != (p.size, p.size):
        img = cv2.resize(img, (p.size, p.size), interpolation=cv2.INTER_AREA)
    f = img.astype(np.float32)
    b, g, r = f[..., 0], f[..., 1], f[..., 2]
    if p.chromatic:
        s = b + g + r
        s[s == 0] = 1.0
        exg = (2.0 * g - r - b) / s  # in [-1, 2]
        out = (exg + 1.0) * (255.0 / 3.0)
    else:
        out = 2.0 * g - r - b
    return np.clip(out, 0, 255).astype(np.uint8)


def exg_mask(bgr: np.ndarray, params: ExGParams | None = None) -> np.ndarray:
    """Binary vegetation mask (uint8 0/1, size x size): ExG, blur, Otsu, open, close."""
    p = params or ExGParams()
    exg = exg_image(bgr, p)
    if p.blur_ksize > 1:
        k = p.blur_ksize | 1
        exg = cv2.GaussianBlur(exg, (k, k), 0)
    _, m = cv2.threshold(exg, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    if p.open_ksize > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN,
                             cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (p.open_ksize,) * 2))
    if p.close_ksize > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE,
                             cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (p.close_ksize,) * 2))
    if m.mean() > p.max_mask_share:
        m[:] = 0
    return m.astype(np.uint8)


def plant_centres(mask: np.ndarray, params: ExGParams | None = None) -> np.ndarray:
    """(n, 3) array of plant centres x, y, weight: centroids of each component's horizontal
    strips (vectorised with bincount over (component, strip) keys)."""
    p = params or ExGParams()
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros((0, 3))
    keep = stats[:, cv2.CC_STAT_AREA] >= p.min_area
    keep[0] = False
    ys, xs = np.nonzero(keep[lab])
    if ys.size == 0:
        return np.zeros((0, 3))
    comp = lab[ys, xs].astype(np.int64)
    n_strips = mask.shape[0] // p.strip_height + 1
    key = comp * n_strips + ys // p.strip_height
    _, inv = np.unique(key, return_inverse=True)
    cnt = np.bincount(inv).astype(np.float64)
    sx = np.bincount(inv, weights=xs.astype(np.float64))
    sy = np.bincount(inv, weights=ys.astype(np.float64))
    ok = cnt >= p.min_strip_pixels
    return np.stack([sx[ok] / cnt[ok], sy[ok] / cnt[ok], cnt[ok]], axis=1)


def _wls(x: np.ndarray, y: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    """Weighted least squares x = a*y + b."""
    A = np.stack([y, np.ones_like(y)], axis=1) * np.sqrt(w)[:, None]
    sol, *_ = np.linalg.lstsq(A, x * np.sqrt(w), rcond=None)
    return float(sol[0]), float(sol[1])


def fit_rows(centres: np.ndarray, params: ExGParams | None = None) -> list[ExGRow]:
    """Sequential Hough + least-squares row lines through the plant centres."""
    p = params or ExGParams()
    H = p.size
    yb = H - 1.0
    slopes = np.arange(-p.slope_max, p.slope_max + 1e-9, p.slope_step)
    lo, hi = -2.0 * H, 3.0 * H
    nb = int((hi - lo) / p.bin_px) + 1
    spread = max(0, round(p.inlier_px / p.bin_px))
    rows: list[ExGRow] = []
    c = centres
    for _ in range(p.max_rows):
        if len(c) < p.min_row_centres:
            break
        x, y, w = c[:, 0], c[:, 1], c[:, 2]
        xb = x[:, None] - slopes[None, :] * (y[:, None] - yb)  # (n, S)
        bi = np.floor((xb - lo) / p.bin_px).astype(np.int64)
        ok = (bi >= 0) & (bi < nb)
        si = np.broadcast_to(np.arange(len(slopes)), bi.shape)
        acc = np.bincount((si[ok] * nb + bi[ok]), weights=np.broadcast_to(w[:, None], bi.shape)[ok],
                          minlength=len(slopes) * nb).reshape(len(slopes), nb)
        if spread:
            cs = np.cumsum(np.pad(acc, ((0, 0), (spread + 1, spread))), axis=1)
            acc = cs[:, 2 * spread + 1:] - cs[:, :-(2 * spread + 1)]
        s_i, b_i = np.unravel_index(int(np.argmax(acc)), acc.shape)
        a = float(slopes[s_i])
        b = lo + (b_i + 0.5) * p.bin_px - a * yb  # x = a*y + b
        inl = np.abs(x - (a * y + b)) <= p.inlier_px
        for _ in range(3):
            if inl.sum() < 2:
                break
            a, b = _wls(x[inl], y[inl], w[inl])
            new = np.abs(x - (a * y + b)) <= p.inlier_px
            if np.array_equal(new, inl) or new.sum() < 2:
                break
            inl = new
        if inl.sum() == 0:
            break
        span = float(y[inl].max() - y[inl].min())
        rows.append(ExGRow(a=a, b=b, support=float(w[inl].sum()), n_centres=int(inl.sum()),
                           y_span=span))
        c = c[~inl]
    return [r for r in rows
            if r.n_centres >= p.min_row_centres and r.y_span >= p.min_row_span * H]


def detect_exg(bgr_image: np.ndarray, params: ExGParams | None = None,
               return_debug: bool = False):
    """Central crop row of a BGR image by the ExG baseline -> RowDetection (in scan space).

    With ``return_debug=True`` returns ``(detection, ExGDebug)`` (mask, centres, rows) for
    overlays. Raises ValueError for an empty or non-3-channel image.
    """
    p = params or ExGParams()
    mask = exg_mask(bgr_image, p)
    centres = plant_centres(mask, p)
    rows = fit_rows(centres, p)
    dbg = ExGDebug(mask=mask, centres=centres, rows=rows)
    H = W = p.size
    # a line whose ends lie more than half an image outside it is no crop row ahead of the
    # robot (a near-horizontal fit through scattered blobs): never offer it as the row
    rows = [r for r in rows if all(-0.5 * W <= r.x_at(y) <= 1.5 * W for y in (0.0, H - 1.0))]
    dbg.rows = rows
    if not rows:
        det = RowDetection.invalid(width=W, height=H)
    else:
        bottoms = np.array([r.x_at(H - 1) for r in rows])
        ci = int(np.argmin(np.abs(bottoms - W / 2.0)))
        r = rows[ci]
        total = float(centres[:, 2].sum()) if len(centres) else 1.0
        conf = float(np.clip(r.support / max(total, 1e-9) * len(rows), 0.0, 1.0))
        det = RowDetection.from_points(r.x_at(0.0), 0.0, r.x_at(H - 1), float(H - 1),
                                       width=W, height=H, confidence=conf,
                                       line_score=r.support)
        dbg.central = ci
    return (det, dbg) if return_debug else det
