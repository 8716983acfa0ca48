"""Does the confidence mean something? Error against confidence, and a reliability table and plot.

Input: the ``per_image.csv`` of ``croprow robustness`` runs (clean and shifted images with their
ground truth) and, optionally, a ``croprow no-row`` result (images without any row: every valid row
there is wrong). A valid row is *wrong* when its heading is off by more than ``WRONG_THETA_DEG``
or its bottom point by more than ``WRONG_P_PX`` (another row, or a row badly misplaced); a row
the robot may steer by should be right, so a useful confidence is low on wrong rows and high on
right ones. ``reliability(rows)`` bins the valid rows by confidence and reports per bin the share
of wrong rows, and for each threshold what a state machine with ``min_confidence`` = threshold
would keep (right rows kept, wrong rows kept).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

WRONG_THETA_DEG = 5.0
WRONG_P_PX = 30.0
BINS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0001)
THRESHOLDS = (0.0, 0.1, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6)


def is_wrong(dtheta: float, dp: float) -> bool:
    """A valid row off the true one by more than WRONG_THETA_DEG or WRONG_P_PX."""
    return dtheta > WRONG_THETA_DEG or dp > WRONG_P_PX


def load_rows(csv_paths: list[str | Path]) -> list[dict]:
    """Valid rows of robustness per_image.csv files: confidence, wrong, dtheta, dp, shift."""
    out = []
    for path in csv_paths:
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                if r["valid"] != "1" or r["dtheta"] in ("", None):
                    continue
                dth, dp = float(r["dtheta"]), float(r["dp"])
                out.append({"confidence": float(r["confidence"]), "dtheta": dth, "dp": dp,
                            "wrong": is_wrong(dth, dp),
                            "shift": r["shift"], "severity": int(r["severity"])})
    return out


def reliability(rows: list[dict], no_row: list[float] | None = None) -> dict:
    """Bins and thresholds (see the module docstring); ``no_row``: confidences of valid rows
    reported on images without rows (all wrong)."""
    conf = np.array([r["confidence"] for r in rows], float)
    wrong = np.array([r["wrong"] for r in rows], bool)
    nr = np.asarray(no_row or [], float)
    bins = []
    for lo, hi in zip(BINS[:-1], BINS[1:]):  # not itertools.pairwise: Python 3.8
        sel = (conf >= lo) & (conf < hi)
        n = int(sel.sum())
        bins.append({"lo": lo, "hi": min(hi, 1.0), "n": n, "wrong": int(wrong[sel].sum()),
                     "wrong_share": float(wrong[sel].mean()) if n else math.nan,
                     "median_dp": float(np.median([r["dp"] for r, s in zip(rows, sel) if s])) if n
                     else math.nan,
                     "no_row": int(((nr >= lo) & (nr < hi)).sum())})
    thresholds = []
    for t in THRESHOLDS:
        keep = conf >= t
        thresholds.append({"min_confidence": t,
                           "right_kept": float((keep & ~wrong).sum() / max((~wrong).sum(), 1)),
                           "wrong_kept": float((keep & wrong).sum() / max(wrong.sum(), 1)),
                           "wrong_share_of_kept": float(wrong[keep].mean()) if keep.any() else math.nan,
                           "no_row_kept": int((nr >= t).sum())})
    auc = math.nan
    if wrong.any() and (~wrong).any():  # P(conf of a right row > conf of a wrong row)
        r_c, w_c = conf[~wrong], conf[wrong]
        auc = float((r_c[:, None] > w_c[None, :]).mean() + 0.5 * (r_c[:, None] == w_c[None, :]).mean())
    return {"n_valid": len(rows), "n_wrong": int(wrong.sum()), "auc_right_over_wrong": auc,
            "wrong_rule": f"dtheta > {WRONG_THETA_DEG} deg or dP > {WRONG_P_PX} px",
            "bins": bins, "thresholds": thresholds, "n_no_row_valid": int(nr.size)}


def write_report(res: dict, rows: list[dict], out: str | Path,
                 no_row: list[float] | None = None) -> None:
    """reliability.json, reliability.md and reliability.png (share of wrong rows per confidence
    bin with counts, and |dP| against confidence)."""
    import matplotlib  # lazy: plots only (0.8 s to import), scoring runs without it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "reliability.json").write_text(json.dumps(res, indent=1))
    lines = [f"# Confidence reliability ({res['n_valid']} valid rows, {res['n_wrong']} wrong: "
             f"{res['wrong_rule']}; {res['n_no_row_valid']} valid rows on no-row images)", "",
             f"P(confidence of a right row > that of a wrong row) = {res['auc_right_over_wrong']:.3f}",
             "", "| confidence | rows | wrong | wrong share | median dP (px) | no-row images |",
             "|---|---|---|---|---|---|"]
    for b in res["bins"]:
        ws = f"{100 * b['wrong_share']:.1f} %" if math.isfinite(b["wrong_share"]) else "-"
        md = f"{b['median_dp']:.1f}" if math.isfinite(b["median_dp"]) else "-"
        lines.append(f"| [{b['lo']:.1f}, {b['hi']:.1f}) | {b['n']} | {b['wrong']} | {ws} | {md} "
                     f"| {b['no_row']} |")
    lines += ["", "| min_confidence | right rows kept | wrong rows kept | wrong share of kept "
                  "| no-row rows kept |", "|---|---|---|---|---|"]
    for t in res["thresholds"]:
        lines.append(f"| {t['min_confidence']:g} | {100 * t['right_kept']:.1f} % | "
                     f"{100 * t['wrong_kept']:.1f} % | {100 * t['wrong_share_of_kept']:.2f} % "
                     f"| {t['no_row_kept']} |")
    (out / "reliability.md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    mids = [0.5 * (b["lo"] + b["hi"]) for b in res["bins"]]
    ax[0].bar(mids, [100 * (b["wrong_share"] if b["n"] else 0) for b in res["bins"]], width=0.09)
    for x, b in zip(mids, res["bins"]):
        ax[0].text(x, 1, str(b["n"]), ha="center", fontsize=7)
    ax[0].set_xlabel("confidence")
    ax[0].set_ylabel("wrong rows (%)")
    ax[0].set_title("share of wrong rows per confidence bin (row count at the bottom)", fontsize=9)
    c = np.array([r["confidence"] for r in rows])
    e = np.array([max(r["dp"], 0.1) for r in rows])
    w = np.array([r["wrong"] for r in rows])
    ax[1].scatter(c[~w], e[~w], s=3, alpha=0.3, label="right")
    ax[1].scatter(c[w], e[w], s=6, color="r", label="wrong")
    if no_row:
        ax[1].scatter(no_row, np.full(len(no_row), 400.0), marker="x", color="k", label="no-row image")
    ax[1].set_yscale("log")
    ax[1].set_xlabel("confidence")
    ax[1].set_ylabel("|dP| (px)")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "reliability.png", dpi=110)
    plt.close(fig)
