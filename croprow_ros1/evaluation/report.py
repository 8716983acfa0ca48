"""Dataset evaluation: epsilon score per image, data class, field variation, crop and overall.

``evaluate_dataset(dataset_dir, detect_fn, out_dir)`` scores any folder laid out as
``image/`` + ``label/`` (same stems; .jpg/.jpeg/.png) and writes to ``out_dir``:

- ``per_image.csv``: image, class, crop, ground truth, detection, errors, failure, error message
- ``summary.json``: overall ``metric.summarize()``; with ``images_per_class``: per class,
  per variation, per crop
- with ``images_per_class`` (image index i belongs to class i // k + 1; the index is the
  numeric stem, or the position in sorted order when stems are not numbers):
  ``per_class.csv``, ``per_variation.csv``, ``per_crop.csv``,
  ``heatmap_{sugar_beet,maize}_{eps_paper,eps_fixed}.png``, ``variations.png``
- ``report.md``: tables of all of the above plus the worst images.

Scoring rules. The set being scored is the whole dataset: a class's (and a crop's) ``eps_paper``
uses the largest errors of the whole set, so classes are comparable and add up to the overall
score, as the paper's per-class and per-variation tables do (their values sit around the
overall score). ``eps_paper_local`` scores a class with its own largest errors instead (with 10
images per class this puts a class's worst image at 0 and so reads far lower).
A variation's score is the mean of the scores of the classes that carry its letter (class 50
"d e f" counts for d, e and f); a crop's ``class_mean`` is the
mean over its classes, its other numbers pool its images. Failures (no detection, a
detector exception, an unreadable image) are scored as the maximum error, never skipped.

Heatmap layout (the paper's Table II / heat-map figures): rows and columns are the variations
a-k; a class with letters {p, q}, p before q, sits at row q, column p (lower triangle); a
single-letter class on the diagonal; the three-letter class 50 "d e f" at row d, columns e
and f, where the paper's table puts it. Cells without a class show 0; cells of a class with
no images in the set show "n/a".
"""

from __future__ import annotations

import csv
import json
import math
import re
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from ..perception.detection import RowDetection
from ..perception.imageio import IMAGE_SUFFIXES, list_images
from .classes import (
    CROPS,
    PAPER_EPS_CROP,
    PAPER_EPS_OVERALL,
    PAPER_EPS_VARIATION,
    VARIATION_IDS,
    VARIATIONS,
    class_of_index,
    load_classes,
)
from .ground_truth import LabelError, central_row_from_label, load_label
from .metric import P_MAX_FIXED, THETA_MAX_FIXED, eps, row_errors, summarize

__all__ = ["DatasetError", "evaluate_dataset", "heatmap_cells", "list_pairs"]


class DatasetError(ValueError):
    """The dataset folder is unusable (missing folders, missing or unreadable labels)."""


def list_pairs(dataset_dir: str | Path) -> list[tuple[Path, Path]]:
    """(image, label) pairs of a dataset folder; DatasetError listing every missing label."""
    d = Path(dataset_dir)
    img_dir, lab_dir = d / "image", d / "label"
    for sub in (img_dir, lab_dir):
        if not sub.is_dir():
            raise DatasetError(f"{d}: expected sub-folders image/ and label/; {sub} is missing")
    images = list_images(img_dir)
    if not images:
        raise DatasetError(f"{img_dir}: no images ({', '.join(IMAGE_SUFFIXES)})")
    labels = {p.stem: p for p in list_images(lab_dir)}
    missing = [p.name for p in images if p.stem not in labels]
    if missing:
        raise DatasetError(f"{lab_dir}: no label for {len(missing)} of {len(images)} images: "
                           + ", ".join(missing))
    return [(p, labels[p.stem]) for p in images]


def heatmap_cells(categories: tuple[str, ...]) -> list[tuple[int, int]]:
    """(row, col) cells of a class in the 11x11 a-k grid (see the module docstring)."""
    idx = sorted(VARIATION_IDS.index(c) for c in categories)
    if len(idx) == 1:
        return [(idx[0], idx[0])]
    if len(idx) == 2:
        return [(idx[1], idx[0])]
    return [(idx[0], j) for j in idx[1:]]


def _fmt(x, pct=False, nd=2) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{100 * x:.{nd}f}" if pct else f"{x:.{nd}f}"


def _mean(xs) -> float:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.mean(xs)) if xs else math.nan


PER_IMAGE_FIELDS = ["image", "class", "crop", "gt_heading_error_deg", "gt_bottom_x", "det_valid",
                    "det_heading_error_deg", "det_bottom_x", "dtheta", "dp", "failure", "error"]


def _write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        path.write_text("")
        return
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in r.items()})


def _json_safe(o):
    if isinstance(o, dict):
        return {str(k): _json_safe(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_json_safe(v) for v in o]
    if isinstance(o, (np.floating, float)):
        return float(o) if math.isfinite(o) else None
    if isinstance(o, np.integer):
        return int(o)
    return o


def evaluate_dataset(dataset_dir: str | Path, detect_fn: Callable[[Path], RowDetection],
                     out_dir: str | Path, images_per_class: int | None = None,
                     progress: bool = True) -> dict:
    """Score ``detect_fn`` on every image of ``dataset_dir``; write the files listed in the
    module docstring to ``out_dir``; return the summary dict (as in summary.json).

    Three steps: ``score_images`` (ground truth, detection and errors per image, per_image.csv),
    ``aggregate`` (overall, per class, variation and crop) and ``write_reports``."""
    dataset_dir, out = Path(dataset_dir), Path(out_dir)
    pairs = list_pairs(dataset_dir)
    gts = ground_truths(pairs, dataset_dir)
    classes = load_classes()
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = score_images(pairs, gts, detect_fn, out / "per_image.csv", classes, images_per_class,
                        progress)
    elapsed = time.perf_counter() - t0
    summary, tables, by_class, var = aggregate(rows, classes, images_per_class)
    summary = {"dataset": str(dataset_dir), "n_images": len(rows),
               "images_per_class": images_per_class,
               "seconds_per_image": elapsed / max(len(rows), 1), **summary}
    return write_reports(out, summary, rows, tables, by_class, var, classes)


def ground_truths(pairs, dataset_dir: Path) -> list:
    """The ground-truth central row of every label; every unusable label is reported at once,
    before any detection (DatasetError)."""
    gts, bad = [], []
    for _, lab in pairs:
        try:
            gts.append(central_row_from_label(load_label(lab)))
        except LabelError as e:
            bad.append(f"{lab.name}: {e}")
    if bad:
        raise DatasetError(f"{dataset_dir / 'label'}: {len(bad)} unusable label(s):\n  "
                           + "\n  ".join(bad))
    return gts


def detect_and_score(detect_fn, x, gt) -> tuple[RowDetection | None, float, float, bool, str]:
    """Run ``detect_fn`` on ``x`` and score it against ``gt``: (detection, dtheta [deg], dP [px],
    failure, error text). A crashing detector or no valid row is a failure, reported per image."""
    det, err = None, ""
    try:
        det = detect_fn(x)
    except Exception as e:
        err = f"{type(e).__name__}: {e}"
    dth, dp = row_errors(det, gt)
    fail = not (math.isfinite(dth) and math.isfinite(dp))
    return det, dth, dp, fail, err or ("no detection" if fail else "")


def score_image(img: Path, gt, detect_fn, cid: int | None, classes) -> dict:
    """One per_image.csv row: the detection of ``img`` against its ground truth ``gt``."""
    if cv2.imread(str(img), cv2.IMREAD_UNCHANGED) is None:
        det, dth, dp, fail, err = None, math.nan, math.nan, True, "unreadable image"
    else:
        det, dth, dp, fail, err = detect_and_score(detect_fn, img, gt)
    valid = bool(det is not None and det.valid)
    return {
        "image": img.name,
        "class": cid,
        "crop": classes[cid].crop if cid else None,
        "gt_heading_error_deg": round(gt.heading_error_deg, 4),
        "gt_bottom_x": round(gt.bottom_x, 3),
        "det_valid": int(valid),
        "det_heading_error_deg": round(det.heading_error_deg, 4) if valid else None,
        "det_bottom_x": round(det.bottom_x, 3) if valid else None,
        "dtheta": None if fail else round(dth, 4),
        "dp": None if fail else round(dp, 3),
        "failure": int(fail),
        "error": err,
    }


def score_images(pairs, gts, detect_fn, csv_path: Path, classes,
                 images_per_class: int | None, progress: bool) -> list[dict]:
    """Score every image; per_image.csv is written and flushed row by row, so that an
    interrupted run keeps what it computed."""
    numeric = all(p.stem.isdigit() for p, _ in pairs)
    rows: list[dict] = []
    with open(csv_path, "w", newline="") as per_image:
        writer = csv.DictWriter(per_image, fieldnames=PER_IMAGE_FIELDS)
        writer.writeheader()
        per_image.flush()
        for pos, ((img, _), gt) in enumerate(tqdm(list(zip(pairs, gts)), desc="evaluate",
                                                  unit="img", disable=not progress)):
            cid = None
            if images_per_class:
                c = class_of_index(int(img.stem) if numeric else pos, images_per_class)
                cid = c if c in classes else None
            rows.append(score_image(img, gt, detect_fn, cid, classes))
            writer.writerow({k: ("" if v is None else v) for k, v in rows[-1].items()})
            per_image.flush()
    return rows


def _errors(rows: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """(dtheta, dP) arrays of rows; a failure is NaN (scored as the maximum error)."""
    t = np.array([math.nan if r["dtheta"] is None else r["dtheta"] for r in rows], float)
    p = np.array([math.nan if r["dp"] is None else r["dp"] for r in rows], float)
    return t, p


def _group_score(sel: list[dict], gtm: float, gpm: float) -> dict:
    """Summary of a group (a class or a crop): eps_paper with the whole set's maxima (as the
    paper's tables), eps_paper_local with the group's own."""
    t, p = _errors(sel)
    s = summarize(t, p)
    s["eps_paper_local"], s["eps_paper"] = s["eps_paper"], eps(t, p, gtm, gpm)
    return s


def aggregate(rows: list[dict], classes, images_per_class: int | None):
    """(summary, {table name: rows}, per-class scores, per-variation scores) of the scored
    rows: overall always, per class / variation / crop when the images carry classes."""
    overall = summarize(*_errors(rows))
    summary: dict = {
        "overall": overall,
        "paper": {"overall": PAPER_EPS_OVERALL, "crop": PAPER_EPS_CROP,
                  "variation": PAPER_EPS_VARIATION},
    }
    tables: dict[str, list[dict]] = {}
    by_class: dict[int, dict] = {}
    var: dict = {}
    if not images_per_class:
        return summary, tables, by_class, var
    gtm, gpm = overall["theta_max_used"], overall["p_max_used"]
    tables["per_class"] = []
    for cid in sorted(classes):
        sel = [r for r in rows if r["class"] == cid]
        if sel:
            by_class[cid] = _group_score(sel, gtm, gpm)
            tables["per_class"].append({"class": cid, "crop": classes[cid].crop,
                                        "categories": classes[cid].label,
                                        **_round(by_class[cid])})
    summary["per_class"] = {str(k): v for k, v in by_class.items()}
    tables["per_variation"] = []
    for v in VARIATION_IDS:
        cl = [c for c in by_class if v in classes[c].categories]
        var[v] = {"name": VARIATIONS[v], "n_classes": len(cl),
                  "n_images": int(sum(by_class[c]["n"] for c in cl)),
                  "eps_paper": _mean(by_class[c]["eps_paper"] for c in cl),
                  "eps_paper_local": _mean(by_class[c]["eps_paper_local"] for c in cl),
                  "eps_fixed": _mean(by_class[c]["eps_fixed"] for c in cl),
                  "failures": _mean(by_class[c]["failures"] for c in cl),
                  "paper_eps": PAPER_EPS_VARIATION[v]}
        tables["per_variation"].append({"variation": v, **_round(var[v])})
    summary["per_variation"] = var
    crops = {}
    tables["per_crop"] = []
    for crop in CROPS:
        sel = [r for r in rows if r["crop"] == crop]
        if not sel:
            continue
        s = _group_score(sel, gtm, gpm)
        cl = [c for c in by_class if classes[c].crop == crop]
        s["class_mean_eps_paper"] = _mean(by_class[c]["eps_paper"] for c in cl)
        s["class_mean_eps_fixed"] = _mean(by_class[c]["eps_fixed"] for c in cl)
        s["n_classes"] = len(cl)
        s["paper_eps"] = PAPER_EPS_CROP.get(crop)
        crops[crop] = s
        tables["per_crop"].append({"crop": crop, **_round(s)})
    summary["per_crop"] = crops
    summary["overall_class_mean_eps_paper"] = _mean(s["eps_paper"] for s in by_class.values())
    return summary, tables, by_class, var


def write_reports(out: Path, summary: dict, rows: list[dict], tables: dict, by_class: dict,
                  var: dict, classes) -> dict:
    """per_class/per_variation/per_crop CSVs and plots (with classes), summary.json and
    report.md; returns the JSON-safe summary."""
    for name, table in tables.items():
        _write_csv(out / f"{name}.csv", table)
    if tables:
        summary["plots"] = _plots(out, by_class, var, classes)
    summary = _json_safe(summary)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    (out / "report.md").write_text(_report(summary, rows, tables.get("per_class", [])))
    return summary


def _round(d: dict, nd: int = 6) -> dict:
    return {k: (round(v, nd) if isinstance(v, float) and math.isfinite(v) else v)
            for k, v in d.items()}


def _plots(out: Path, by_class: dict, var: dict, classes) -> list[str]:
    import matplotlib  # lazy: plots only (0.8 s to import), scoring runs without it
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    letters = list(VARIATION_IDS)
    for crop in CROPS:
        crop_classes = [c for c in classes.values() if c.crop == crop]
        for key in ("eps_paper", "eps_fixed"):
            grid = np.zeros((11, 11))
            text = [["0"] * 11 for _ in range(11)]
            for c in crop_classes:
                s = by_class.get(c.id)
                for r, k in heatmap_cells(c.categories):
                    if s is None or s.get(key) is None or not math.isfinite(s[key]):
                        text[r][k] = f"n/a\n({c.id})"
                    else:
                        grid[r, k] = 100.0 * s[key]
                        text[r][k] = f"{grid[r, k]:.1f}\n({c.id})"
            fig, ax = plt.subplots(figsize=(8.5, 7.5))
            im = ax.imshow(grid, cmap="viridis", vmin=0, vmax=100)
            for r in range(11):
                for k in range(11):
                    ax.text(k, r, text[r][k], ha="center", va="center", fontsize=6.5,
                            color="white" if grid[r, k] < 60 else "black")
            names = [f"{v} {VARIATIONS[v]}" for v in letters]
            ax.set_xticks(range(11), names, rotation=60, ha="right", fontsize=7)
            ax.set_yticks(range(11), names, fontsize=7)
            ax.set_title(f"{crop.replace('_', ' ')}: {key} (%) per data class "
                         f"(class id in brackets, 0 = no such class)", fontsize=9)
            fig.colorbar(im, ax=ax, fraction=0.046)
            fig.tight_layout()
            name = f"heatmap_{crop}_{key}.png"
            fig.savefig(out / name, dpi=110)
            plt.close(fig)
            files.append(name)
    fig, ax = plt.subplots(figsize=(9, 4))
    x = np.arange(len(letters))
    ours = [100 * var[v]["eps_paper"] if math.isfinite(var[v]["eps_paper"]) else 0.0
            for v in letters]
    fixed = [100 * var[v]["eps_fixed"] if math.isfinite(var[v]["eps_fixed"]) else 0.0
             for v in letters]
    ax.bar(x - 0.27, ours, 0.27, label="eps_paper (this run)")
    ax.bar(x, fixed, 0.27, label="eps_fixed (this run)")
    ax.bar(x + 0.27, [PAPER_EPS_VARIATION[v] for v in letters], 0.27, label="paper (U-Net)")
    ax.set_xticks(x, [f"{v}\n{VARIATIONS[v]}" for v in letters], fontsize=7)
    ax.set_ylabel("epsilon (%)")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("epsilon per field variation (mean of its class scores)")
    fig.tight_layout()
    fig.savefig(out / "variations.png", dpi=110)
    plt.close(fig)
    files.append("variations.png")
    return files


def _report(summary: dict, rows: list[dict], per_class_rows: list[dict]) -> str:
    o = summary["overall"]
    L = [f"# Crop-row detection evaluation: {summary['dataset']}", "",
         f"{summary['n_images']} images, {summary['seconds_per_image'] * 1000:.1f} ms per image "
         f"(detection + reading). Scores in percent. eps_paper: bounds = the largest errors on "
         f"the set scored (theta {_fmt(o['theta_max_used'])} deg, P {_fmt(o['p_max_used'])} px "
         f"overall); eps_fixed: {THETA_MAX_FIXED:g} deg and {P_MAX_FIXED:g} px. Failures "
         f"(no detection) are scored as the maximum error.", "",
         "## Overall", "",
         "| n | eps_paper | eps_fixed | failures | dtheta median / p95 / max (deg) "
         "| dP median / p95 / max (px) |",
         "|---|---|---|---|---|---|",
         f"| {o['n']} | {_fmt(o['eps_paper'], True)} | {_fmt(o['eps_fixed'], True)} "
         f"| {_fmt(o['failures'], True, 1)} % ({o['n_failures']}) "
         f"| {_fmt(o['theta_median'])} / {_fmt(o['theta_p95'])} / {_fmt(o['theta_max'])} "
         f"| {_fmt(o['offset_median'], nd=1)} / {_fmt(o['offset_p95'], nd=1)} / "
         f"{_fmt(o['offset_max'], nd=1)} |", "",
         f"Paper (U-Net + triangle scan, CRDLD v2.1 test): {PAPER_EPS_OVERALL} overall.", ""]
    if "per_variation" in summary:
        L += ["## Per field variation (mean of class scores)", "",
              "| id | variation | classes | images | eps_paper | eps_paper_local | eps_fixed "
              "| failures | paper |", "|---|---|---|---|---|---|---|---|---|"]
        for v, e in summary["per_variation"].items():
            L.append(f"| {v} | {e['name']} | {e['n_classes']} | {e['n_images']} "
                     f"| {_fmt(e['eps_paper'], True)} | {_fmt(e['eps_paper_local'], True)} "
                     f"| {_fmt(e['eps_fixed'], True)} | {_fmt(e['failures'], True, 1)} "
                     f"| {e['paper_eps']:.2f} |")
        L += ["", "## Per crop", "",
              "| crop | classes | images | eps_paper (pooled) | eps_paper (class mean) "
              "| eps_fixed | failures | paper |", "|---|---|---|---|---|---|---|---|"]
        for crop, s in summary.get("per_crop", {}).items():
            L.append(f"| {crop} | {s['n_classes']} | {s['n']} | {_fmt(s['eps_paper'], True)} "
                     f"| {_fmt(s['class_mean_eps_paper'], True)} | {_fmt(s['eps_fixed'], True)} "
                     f"| {_fmt(s['failures'], True, 1)} | {s['paper_eps']} |")
        L += ["", "## Per data class", "",
              "| class | crop | categories | n | eps_paper | eps_paper_local | eps_fixed "
              "| failures | dtheta median | dP median |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in per_class_rows:
            L.append(f"| {r['class']} | {r['crop']} | {r['categories']} | {r['n']} "
                     f"| {_fmt(r['eps_paper'], True)} | {_fmt(r['eps_paper_local'], True)} "
                     f"| {_fmt(r['eps_fixed'], True)} | {_fmt(r['failures'], True, 1)} "
                     f"| {_fmt(r['theta_median'])} | {_fmt(r['offset_median'], nd=1)} |")
        L += ["", "Plots: " + ", ".join(f"[{p}]({p})" for p in summary.get("plots", [])), ""]

    def badness(r):
        if r["failure"]:
            return 2.0
        return min(r["dtheta"] / THETA_MAX_FIXED, 1) + min(r["dp"] / P_MAX_FIXED, 1)

    worst = sorted(rows, key=badness, reverse=True)[:10]
    L += ["## Worst images", "", "| image | class | dtheta (deg) | dP (px) | note |",
          "|---|---|---|---|---|"]
    for r in worst:
        note = re.sub(r"[|\n]", " ", r["error"]) if r["failure"] else ""
        L.append(f"| {r['image']} | {r['class'] or ''} | "
                 f"{'fail' if r['failure'] else _fmt(r['dtheta'])} | "
                 f"{'fail' if r['failure'] else _fmt(r['dp'], nd=1)} | {note} |")
    L.append("")
    return "\n".join(L)
