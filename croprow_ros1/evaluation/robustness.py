"""Shift benchmark: the epsilon score of a detector under every shift of the suite, at three severities.

``run_robustness(dataset_dir, detect_fn, out_dir)`` scores a labelled CRDLD-layout folder
(``image/`` + ``label/``) clean and under each shift of ``croprow_ros1.evaluation.shifts.SHIFTS``
at severities 1-3, and writes to ``out_dir``:

- ``per_image.csv``: shift, severity, image, validity, confidence, errors, failure
- ``results.json``: the clean summary, one ``metric.summarize()`` per shift and severity, and the
  summary figures (mean eps_fixed and failures over the shifts at each severity, the worst shift)
- ``table.md``: the same as tables (eps_fixed, failures, median errors)
- ``robustness.png``: eps_fixed and failures per shift and severity, the clean score as a line

A failure is an image without a valid row (the robot would stop), scored as the maximum error
(``metric.summarize``). Geometric shifts move the label with the image; an image whose moved
label holds no usable central row is left out of that shift (counted in ``n_label_lost``).
``confident_wrong`` per shift: the share of images with a row the state machine would steer by
(valid, confidence >= its default ``min_confidence``, not from the fallback anchor) that is wrong
(``reliability``'s rule: off by more than 5 deg or 30 px): a scan that always reports some row
has few failures, and these.

With ``label_fn`` (mask -> RowDetection: the same scan on a mask) each shifted image's own true
label is scanned too (``label_*`` columns, a ``label_scan`` summary per shift): a failure there is
the scan's or the benchmark's (a row the scan cannot represent, a ground truth it cannot score),
not the network's; the network's share is the failures where the label scan holds a row.
A ``detect_fn`` that returns ``(mask, RowDetection)`` also gets ``row_recall`` per image: the
share of the true central row's labelled image rows on which the mask shows it (``mask_row_recall``);
low on the detector's own failures means the network did not paint the row, high that the scan
missed a row the mask holds.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from .. import SCAN_SIZE
from ..perception.detection import RowDetection
from ..perception.scan import SHIFTS_ALL_FAILED, prepare_mask, row_support
from .ground_truth import LabelError, binarize_label, central_row_from_label, load_label
from .metric import summarize
from .reliability import WRONG_P_PX, WRONG_THETA_DEG, is_wrong
from .report import detect_and_score, list_pairs
from .shifts import SEVERITIES, SHIFTS, apply_shift

__all__ = ["mask_row_recall", "run_robustness", "subsample"]

FIELDS = ("shift", "severity", "image", "valid", "confidence", "shifts", "dtheta", "dp", "failure", "error",
          "label_valid", "label_dtheta", "label_dp", "label_failure", "row_recall")


def subsample(pairs: list, n: int | None) -> list:
    """``n`` pairs spread evenly over the sorted set (all when n is None or >= len)."""
    if n is None or n >= len(pairs):
        return list(pairs)
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    idx = np.unique(np.linspace(0, len(pairs) - 1, n).round().astype(int))
    return [pairs[i] for i in idx]


def _score(detect_fn, bgr, gt) -> dict:
    det, dth, dp, fail, err = detect_and_score(detect_fn, bgr, gt)
    valid = bool(det is not None and det.valid)
    return {"valid": int(valid), "confidence": round(float(det.confidence), 4) if det is not None else 0.0,
            "shifts": det.shifts if det is not None else "", "dtheta": None if fail else round(dth, 4),
            "dp": None if fail else round(dp, 3), "failure": int(fail), "error": err}


def mask_row_recall(mask: np.ndarray, gt) -> float:
    """Share of the true central row's labelled image rows (its extent y0..y1) on which the mask
    reaches the scan's support level within its half width of the row (``scan.row_support``)."""
    c = gt.central
    y0 = int(np.clip(math.floor(c.y0), 0, SCAN_SIZE - 1))
    y1 = int(np.clip(math.ceil(c.y1), 0, SCAN_SIZE - 1))
    return row_support(prepare_mask(mask), gt.top_x, gt.bottom_x, y0, y1 + 1)


def _label_score(label_fn, lab, gt) -> dict:
    """The scan on the image's own true label (0/1 mask), scored against that label's row."""
    s = _score(lambda m: label_fn(m.astype(np.float32)), lab, gt)
    return {"label_valid": s["valid"], "label_dtheta": s["dtheta"], "label_dp": s["dp"],
            "label_failure": s["failure"]}


def _steer_confidence() -> float:
    """The state machine's default min_confidence: a row at or above it is steered by."""
    from ..control.params import StateMachineParams

    return StateMachineParams().min_confidence


def _summary(rows: list[dict], prefix: str = "") -> dict:
    t = np.array([math.nan if r[prefix + "dtheta"] is None else r[prefix + "dtheta"] for r in rows], float)
    p = np.array([math.nan if r[prefix + "dp"] is None else r[prefix + "dp"] for r in rows], float)
    out = summarize(t, p)
    if not prefix:
        steer = _steer_confidence()
        # the state machine never steers by a row from the fallback anchor (--paper-fallback)
        wrong = [r for r in rows if r["valid"] and r["confidence"] >= steer
                 and r.get("shifts") != SHIFTS_ALL_FAILED and r["dtheta"] is not None
                 and is_wrong(r["dtheta"], r["dp"])]
        out["confident_wrong"] = len(wrong) / len(rows) if rows else math.nan
    return out


def _label_summary(rows: list[dict]) -> dict:
    """The label scan's eps_fixed and failures, and the failures of the detector where the label
    scan held a row (the network's share)."""
    s = _summary(rows, "label_")
    own = [r for r in rows if r["failure"] and not r["label_failure"]]
    recall = [r["row_recall"] for r in own if r.get("row_recall") is not None]
    return {"eps_fixed": s["eps_fixed"], "failures": s["failures"], "n_failures": s["n_failures"],
            "detector_only_failures": len(own) / len(rows) if rows else math.nan,
            "detector_only_row_recall_median": float(np.median(recall)) if recall else math.nan}


def run_robustness(dataset_dir: str | Path, detect_fn: Callable[[np.ndarray], RowDetection],
                   out_dir: str | Path, shifts: list[str] | None = None,
                   severities: tuple[int, ...] = SEVERITIES, n: int | None = None, seed: int = 0,
                   progress: bool = True, description: str = "",
                   label_fn: Callable[[np.ndarray], RowDetection] | None = None) -> dict:
    """Score ``detect_fn`` (BGR image -> RowDetection, or (mask, RowDetection)) clean and under
    each shift, and with ``label_fn`` (512 x 512 float mask -> RowDetection) the scan on each
    image's own true label;
    write the files listed in the module docstring to ``out_dir``; return results.json's dict."""
    names = list(SHIFTS) if not shifts else list(shifts)
    for name in names:
        if name not in SHIFTS:
            raise ValueError(f"unknown shift {name!r}; known: {', '.join(SHIFTS)}")
    for s in severities:
        if s not in SEVERITIES:
            raise ValueError(f"severity must be one of {SEVERITIES}, got {s}")
    pairs = subsample(list_pairs(dataset_dir), n)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = []
    for img_path, lab_path in pairs:
        bgr = cv2.imread(str(img_path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise ValueError(f"unreadable image {img_path}")
        lab = binarize_label(load_label(lab_path))
        data.append((img_path.name, bgr, lab, central_row_from_label(lab)))

    rows: list[dict] = []
    lost: dict[str, int] = {}
    clean_label: dict[int, dict] = {}  # the unmoved label's scan, shared by the non-geometric shifts
    last_mask: list = []

    def detect(img):
        out = detect_fn(img)
        if isinstance(out, tuple):
            mask, out = out
            last_mask.append(mask)
        return out

    t0 = time.perf_counter()
    jobs = [("clean", 0)] + [(name, s) for name in names for s in severities]
    bar = tqdm(total=len(jobs) * len(data), desc="robustness", unit="img", disable=not progress)
    for j, (name, sev) in enumerate(jobs):
        for i, (stem, bgr, lab, gt0) in enumerate(data):
            bar.update(1)
            if name == "clean":
                img, gt = bgr, gt0
            else:
                rng = np.random.default_rng([seed, j, i])
                img, lab2 = apply_shift(name, sev, bgr, lab, rng)
                gt = gt0
                if SHIFTS[name].kind == "geometric":  # the label moved with the image
                    try:
                        gt = central_row_from_label(lab2)
                    except LabelError:
                        lost[f"{name}/{sev}"] = lost.get(f"{name}/{sev}", 0) + 1
                        continue
            last_mask.clear()
            row = {"shift": name, "severity": sev, "image": stem, **_score(detect, img, gt)}
            if label_fn is not None:
                if name != "clean" and SHIFTS[name].kind == "geometric":
                    row.update(_label_score(label_fn, lab2, gt))
                else:
                    if i not in clean_label:
                        clean_label[i] = _label_score(label_fn, lab, gt0)
                    row.update(clean_label[i])
            if last_mask and last_mask[0] is not None:
                row["row_recall"] = round(mask_row_recall(last_mask[0], gt), 3)
            rows.append(row)
    bar.close()
    elapsed = time.perf_counter() - t0
    with open(out / "per_image.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[k for k in FIELDS if any(k in r for r in rows)])
        w.writeheader()
        w.writerows(rows)

    clean_rows = [r for r in rows if r["shift"] == "clean"]
    clean = _summary(clean_rows)
    if label_fn is not None:
        clean["label_scan"] = _label_summary(clean_rows)
    table: dict[str, dict[str, dict]] = {}
    for name in names:
        table[name] = {}
        for sev in severities:
            sel = [r for r in rows if r["shift"] == name and r["severity"] == sev]
            if sel:
                s = _summary(sel)
                s["n_label_lost"] = lost.get(f"{name}/{sev}", 0)
                if label_fn is not None:
                    s["label_scan"] = _label_summary(sel)
                table[name][str(sev)] = s
    per_sev = {}
    for sev in severities:
        vals = [table[nm][str(sev)] for nm in names if str(sev) in table[nm]]
        if not vals:
            continue
        worst = min(((nm, table[nm][str(sev)]) for nm in names if str(sev) in table[nm]),
                    key=lambda kv: kv[1]["eps_fixed"])
        per_sev[str(sev)] = {
            "mean_eps_fixed": float(np.mean([v["eps_fixed"] for v in vals])),
            "mean_failures": float(np.mean([v["failures"] for v in vals])),
            "max_failures": float(max(v["failures"] for v in vals)),
            "max_eps_fixed_drop": float(max(clean["eps_fixed"] - v["eps_fixed"] for v in vals)),
            "mean_offset_median": float(np.mean([v["offset_median"] for v in vals])),
            "mean_confident_wrong": float(np.mean([v["confident_wrong"] for v in vals])),
            "worst_shift": worst[0], "worst_eps_fixed": worst[1]["eps_fixed"]}
        if label_fn is not None:
            per_sev[str(sev)]["label_scan_mean_failures"] = float(np.mean(
                [v["label_scan"]["failures"] for v in vals]))
    results = {"dataset": str(dataset_dir), "detector": description, "n_images": len(data),
               "seed": seed, "seconds": elapsed, "clean": clean, "shifts": table, "summary": per_sev,
               "suite": {nm: {"kind": SHIFTS[nm].kind, "levels": [str(v) for v in SHIFTS[nm].levels],
                              "unit": SHIFTS[nm].unit, "description": SHIFTS[nm].description}
                         for nm in names}}
    (out / "results.json").write_text(json.dumps(results, indent=1, default=float))
    (out / "table.md").write_text(_table(results, names, severities))
    _plot(out / "robustness.png", results, names, severities)
    return results


def _pct(x: float) -> str:
    return f"{100 * x:.2f}" if math.isfinite(x) else "-"


def _table(res: dict, names: list[str], severities) -> str:
    c = res["clean"]
    lines = [f"# Shift benchmark: {res['dataset']} ({res['n_images']} images)", "",
             f"Detector: {res['detector'] or '-'}", "",
             f"Clean: eps_fixed {_pct(c['eps_fixed'])} %, failures {_pct(c['failures'])} %, "
             f"median {c['theta_median']:.2f} deg / {c['offset_median']:.1f} px, "
             f"wrong rows steered by {_pct(c['confident_wrong'])} %", ""]
    if "label_scan" in c:
        ls = c["label_scan"]
        lines += [f"The same scan on the true labels, clean: failures {_pct(ls['failures'])} %, "
                  f"eps_fixed {_pct(ls['eps_fixed'])} %", ""]
    lines += ["| severity | mean eps_fixed | mean failures | worst failures | largest eps_fixed drop "
              "| worst shift | mean wrong rows steered by |",
              "|---|---|---|---|---|---|---|"]
    for sev in severities:
        s = res["summary"].get(str(sev))
        if s:
            lines.append(f"| {sev} | {_pct(s['mean_eps_fixed'])} % | {_pct(s['mean_failures'])} % | "
                         f"{_pct(s['max_failures'])} % | {100 * s['max_eps_fixed_drop']:.2f} pt | "
                         f"{s['worst_shift']} ({_pct(s['worst_eps_fixed'])} %) | "
                         f"{_pct(s['mean_confident_wrong'])} % |")
    head = " | ".join(f"sev {s}" for s in severities)
    sections = [("eps_fixed (%)", ("eps_fixed",), _pct), ("failures (%)", ("failures",), _pct),
                (f"wrong rows steered by (%): valid, confidence >= {_steer_confidence():g}, off by more "
                 f"than {WRONG_THETA_DEG:g} deg or {WRONG_P_PX:g} px", ("confident_wrong",), _pct),
                ("median dtheta (deg)", ("theta_median",), lambda v: f"{v:.2f}"),
                ("median dP (px)", ("offset_median",), lambda v: f"{v:.1f}")]
    if "label_scan" in c:
        sections += [("failures of the same scan on the shift's own true label (%): the scan's or the "
                      "benchmark's share", ("label_scan", "failures"), _pct),
                     ("failures where the scan on the true label holds a row (%): the detector's share",
                      ("label_scan", "detector_only_failures"), _pct)]
        if any(math.isfinite(v["label_scan"]["detector_only_row_recall_median"])
               for t in res["shifts"].values() for v in t.values()):
            sections += [("median row recall of the mask on the detector's own failures (share of the "
                          "true row's image rows the mask shows; - : none)",
                          ("label_scan", "detector_only_row_recall_median"), lambda v: f"{v:.2f}"
                          if math.isfinite(v) else "-")]

    def get(cell, keys):
        for k in keys:
            cell = cell[k]
        return cell

    for title, keys, fmt in sections:
        lines += ["", f"## {title}", "", f"| shift | levels | {head} |",
                  "|---|---|" + "---|" * len(severities)]
        for nm in names:
            levels = ", ".join(res["suite"][nm]["levels"])
            cells = [fmt(get(res["shifts"][nm][str(s)], keys)) if str(s) in res["shifts"][nm] else "-"
                     for s in severities]
            lines.append(f"| {nm} | {levels} ({res['suite'][nm]['unit']}) | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _plot(path: Path, res: dict, names: list[str], severities) -> None:
    import matplotlib  # lazy: plots only (0.8 s to import), scoring runs without it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(max(8, 0.7 * len(names) + 2), 7), sharex=True)
    x = np.arange(len(names))
    w = 0.8 / max(len(severities), 1)
    for k, sev in enumerate(severities):
        e = [100 * res["shifts"][nm].get(str(sev), {}).get("eps_fixed", math.nan) for nm in names]
        f = [100 * res["shifts"][nm].get(str(sev), {}).get("failures", math.nan) for nm in names]
        axes[0].bar(x + (k - (len(severities) - 1) / 2) * w, e, w, label=f"severity {sev}")
        axes[1].bar(x + (k - (len(severities) - 1) / 2) * w, f, w, label=f"severity {sev}")
    axes[0].axhline(100 * res["clean"]["eps_fixed"], color="k", lw=1, ls="--", label="clean")
    axes[1].axhline(100 * res["clean"]["failures"], color="k", lw=1, ls="--", label="clean")
    lo = min([100 * v.get("eps_fixed", 100) for t in res["shifts"].values() for v in t.values()] + [95])
    axes[0].set_ylim(max(0, lo - 1), 100)
    axes[0].set_ylabel("eps_fixed (%)")
    axes[1].set_ylabel("failures (%)")
    axes[1].set_xticks(x, names, rotation=40, ha="right")
    axes[0].legend(ncol=4, fontsize=8)
    axes[0].set_title(f"Shift benchmark, {res['n_images']} images: {res['detector']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
