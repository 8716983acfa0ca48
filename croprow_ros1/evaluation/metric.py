"""The paper's epsilon score and raw error statistics (docs/requirements.md "The epsilon score" [V-B]).

eps = 1 - (1/2N) * sum_i (dtheta_i / dtheta_max + dP_i / dP_max)

``eps_paper`` takes dtheta_max and dP_max as the method's largest errors on the set scored;
``eps_fixed`` uses fixed bounds (90 deg, 512 px). An image with no detection (nan errors) is a
failure: it is scored as the maximum error under either normalisation, never skipped. Scores
are fractions in [0, 1] (multiply by 100 for the paper's percentages).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["P_MAX_FIXED", "THETA_MAX_FIXED", "eps", "row_errors", "summarize"]

THETA_MAX_FIXED = 90.0
P_MAX_FIXED = 512.0


def row_errors(det, gt) -> tuple[float, float]:
    """Absolute heading error (deg) and bottom-point error (px) of a detection against the
    ground-truth central row; (nan, nan) for an invalid or non-finite detection."""
    if det is None or not getattr(det, "valid", False):
        return math.nan, math.nan
    th, bx = float(det.heading_error_deg), float(det.bottom_x)
    if not (math.isfinite(th) and math.isfinite(bx)):
        return math.nan, math.nan
    return abs(th - float(gt.heading_error_deg)), abs(bx - float(gt.bottom_x))


def _arr(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).ravel()


def eps(dtheta, dp, theta_max: float, p_max: float) -> float:
    """Epsilon score with the given bounds; nan errors (failures) count as the bound.

    Errors above a bound are clipped to it (only matters for fixed bounds), so every image's
    term lies in [0, 1]. A bound of 0 (all errors zero) makes that term 0. nan for N = 0.
    """
    t, p = _arr(dtheta), _arr(dp)
    if t.shape != p.shape:
        raise ValueError(f"dtheta and dp differ in length: {t.shape} vs {p.shape}")
    if t.size == 0:
        return math.nan
    fail = ~(np.isfinite(t) & np.isfinite(p))
    t = np.where(fail, theta_max, t)
    p = np.where(fail, p_max, p)
    tn = np.clip(t / theta_max, 0.0, 1.0) if theta_max > 0 else np.zeros_like(t)
    pn = np.clip(p / p_max, 0.0, 1.0) if p_max > 0 else np.zeros_like(p)
    return float(1.0 - (tn.sum() + pn.sum()) / (2.0 * t.size))


def _stats(x: np.ndarray, fill: float) -> tuple[float, float, float]:
    if x.size == 0:
        return math.nan, math.nan, math.nan
    y = np.where(np.isfinite(x), x, fill)
    return float(np.median(y)), float(np.percentile(y, 95)), float(y.max())


def summarize(dtheta, dp) -> dict:
    """n, eps_paper, eps_fixed, failures (share), n_failures, theta_median/p95/max,
    offset_median/p95/max, theta_max_used/p_max_used (the paper-form bounds).

    eps_paper: bounds = the largest finite errors on the set; failures are scored at those
    maxima (term 1 each). Degenerate case: when failures exist and a finite maximum is 0 (or
    every image failed), that bound falls back to the fixed one so failures still score 0;
    with no failures and all errors 0, eps_paper = 1. Raw statistics score a failure as the
    largest possible error, max(fixed bound, largest finite error): 90 deg / 512 px unless a
    detection was even worse, so a failure never looks better than any detection.
    """
    t, p = _arr(dtheta), _arr(dp)
    if t.shape != p.shape:
        raise ValueError(f"dtheta and dp differ in length: {t.shape} vs {p.shape}")
    n = int(t.size)
    fail = ~(np.isfinite(t) & np.isfinite(p))
    nf = int(fail.sum())
    ok_t, ok_p = t[~fail], p[~fail]
    tmax = float(ok_t.max()) if ok_t.size else 0.0
    pmax = float(ok_p.max()) if ok_p.size else 0.0
    # degenerate bounds: with failures present, a zero (or absent) maximum would let failures
    # score perfectly; fall back to the fixed bounds for that term
    if nf and tmax <= 0.0:
        tmax = THETA_MAX_FIXED
    if nf and pmax <= 0.0:
        pmax = P_MAX_FIXED
    e_paper = eps(t, p, tmax, pmax)
    e_fixed = eps(t, p, THETA_MAX_FIXED, P_MAX_FIXED)
    th_fill = max(THETA_MAX_FIXED, tmax)
    p_fill = max(P_MAX_FIXED, pmax)
    tm, t95, tmx = _stats(t, th_fill if nf else 0.0)
    pm, p95, pmx = _stats(p, p_fill if nf else 0.0)
    return {
        "n": n,
        "eps_paper": e_paper,
        "eps_fixed": e_fixed,
        "failures": (nf / n) if n else math.nan,
        "n_failures": nf,
        "theta_max_used": tmax,
        "p_max_used": pmax,
        "theta_median": tm, "theta_p95": t95, "theta_max": tmx,
        "offset_median": pm, "offset_p95": p95, "offset_max": pmx,
    }
