"""Row-end perception decomposed (`croprow row-end`): who errs while the row's end is in view.

Per frame of closed-loop servo trials in the simulator (``sim.loop.run_trial``: the robot
drives by the perception under test), four lines against the true central row (the row's
nominal centre line, as the label draws it and the servo metric judges):

- ``loop``: the row the controller steered by (the tracked row, end-of-row filtered);
- ``mask``: the frame's own nodes' scan on the perception's mask (no tracker);
- ``label``: the same scan on the true label mask (what the scan and the truth cost);
- ``plants``: the line through the true row's own plants (``followed_plants``; their leaf
  polygons drawn as a mask, one area-weighted centroid per image row, least squares): what
  the image shows of the row. The simulator places every plant off the row's line
  (``sim.field``: 1.2 cm + 0.1 x the plant size, standard deviation), so a short stretch of
  row (the last few plants) has a line of its own that no perception can tell from the row's.
  A crude estimate (a rosette's area is not centred on its stem): a trend, not a floor.

Errors are signed (detected - true; heading in degrees, > 0 bottom right of top; x in
scan-space px at the image top y = 0 and bottom y = H - 1) and binned by the distance from
base_link to the row's end. The contact sheet shows frames at given distances before the end.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .. import SCAN_SIZE

#: distance-to-end bins of the table [m]
BINS_M = (0.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.5, 6.5, math.inf)
#: the lines compared (see the module docstring)
LINES = ("loop", "mask", "label", "plants")
#: distances before the row's end shown on the contact sheet [m]
SHEET_AT_M = (3.0, 2.5, 2.0, 1.5)
#: a plant line needs this many image rows with plant pixels
PLANT_MIN_ROWS = 30


@dataclass
class LineError:
    """A line's signed errors against the true row (nan: no line)."""

    dtheta: float = math.nan
    dtop: float = math.nan
    dbottom: float = math.nan

    @classmethod
    def of(cls, top: float, bottom: float, true_top: float, true_bottom: float) -> LineError:
        if not (math.isfinite(top) and math.isfinite(bottom)):
            return cls()
        h = SCAN_SIZE - 1
        dth = math.degrees(math.atan2(bottom - top, h)) - math.degrees(math.atan2(true_bottom - true_top, h))
        return cls(dth, top - true_top, bottom - true_bottom)


def plants_mask(renderer, pose, row: int | None = None) -> np.ndarray:
    """The leaf polygons of one row's plants (default: the central row) as a 512x512 uint8 mask
    in scan space, seen from ``pose``; leaves behind the camera are left out."""
    fld, cam = renderer.field, renderer.camera
    P = fld.plants
    row = fld.central if row is None else row
    out = np.zeros((SCAN_SIZE, SCAN_SIZE), np.uint8)
    if len(P.verts) == 0:
        return out
    leaves = P.verts[P.row[P.plant] == row]
    if len(leaves) == 0:
        return out
    uv, z = cam.project(pose, leaves)
    for k in np.flatnonzero((z > 0.05).all(axis=1)):
        q = cam.to_scan(uv[k])
        cv2.fillPoly(out, [np.round(np.clip(q, -1e4, 1e4) * 16).astype(np.int32)], 255, cv2.LINE_8, 4)
    return out


def centre_line(mask: np.ndarray) -> tuple[float, float] | None:
    """(x at y = 0, x at y = H - 1) of the least-squares line through the area-weighted centroid
    of every image row of a mask that holds one object (a single row's plants), each row
    weighted by its area; None with fewer than PLANT_MIN_ROWS rows."""
    m = mask.astype(np.float64)
    area = m.sum(axis=1)
    ys = np.flatnonzero(area > 0)
    if ys.size < PLANT_MIN_ROWS:
        return None
    xs = (m[ys] * np.arange(m.shape[1])).sum(axis=1) / area[ys]
    a, b = np.polyfit(ys.astype(float), xs, 1, w=np.sqrt(area[ys]))
    return float(b), float(a * (SCAN_SIZE - 1) + b)


def followed_plants(renderer, pose, row: int, true_bottom: float):
    """(plants mask, centre line or None) of the true row's plants: of the row ``row`` the robot
    is nearest to and its two neighbours (a start at a large heading sees the row ahead, which
    may be a neighbour), the one whose line's bottom lies nearest the true row's."""
    best = None
    n = len(renderer.field.offsets)
    for r in (row, row - 1, row + 1):
        if not 0 <= r < n:
            continue
        pm = plants_mask(renderer, pose, r)
        ln = centre_line(pm)
        if ln is not None and (best is None or abs(ln[1] - true_bottom) < abs(best[1][1] - true_bottom)):
            best = (pm, ln)
        if best is None and r == row:
            best = (pm, None)
    return best if best is not None else (np.zeros((SCAN_SIZE, SCAN_SIZE), np.uint8), None)


def decompose(scenario, trials: int, seed: int, perception: str = "unet", law: str = "ibvs",
              threads: int = 1, model: str | None = None, sheet_trials: int = 3,
              progress=None) -> tuple[list[dict], list[tuple]]:
    """(one dict per frame with a true row, the contact sheet's frames) of ``trials`` servo
    trials from ``seed``; each sheet frame: (trial, distance, image, mask, label, plants mask,
    the four lines (top, bottom) or None, true (top, bottom))."""
    from ..perception.pipeline import PerceptionConfig, RowPerception
    from ..sim.field import Field
    from ..sim.loop import make_perception, run_trial
    from ..sim.render import Camera, Renderer

    per = make_perception(perception, threads, model)
    own = RowPerception(PerceptionConfig(detector="mask", track=None))  # each frame on its own
    L = scenario.field.row_length
    rows, sheet = [], []
    for i in range(trials):
        res = run_trial(scenario, seed + i, per, perception, law, "servo", keep_images=1 << 30)
        # the trial's field and renderer again (seeded): the label and plants of each pose
        ren = Renderer(Field(scenario.field, seed=seed + i), Camera(scenario.camera), seed=seed + i)
        todo = list(SHEET_AT_M) if i < sheet_trials else []
        for k, (f, (img, mask, det, gt)) in enumerate(zip(res.frames, res.images)):
            if gt is None:
                continue
            label = ren.label(f.pose)
            pm, plants = followed_plants(ren, f.pose, f.row, gt.bottom_x)
            d_mask, d_label = own.detect_mask(mask), own.detect_mask(label)
            lines = {
                "loop": (det.anchor_x, det.bottom_x) if det.valid else None,
                "mask": (d_mask.anchor_x, d_mask.bottom_x) if d_mask.valid else None,
                "label": (d_label.anchor_x, d_label.bottom_x) if d_label.valid else None,
                "plants": plants,
            }
            r = {"trial": i, "frame": k, "to_end_m": L - f.s, "lateral_cm": 100 * f.lateral,
                 "heading_deg": math.degrees(f.heading), "true_top": gt.top_x,
                 "true_bottom": gt.bottom_x, "loop_shifts": det.shifts,
                 "label_top_y": int(np.flatnonzero(label.any(axis=1))[0]) if label.any() else -1}
            for name, ln in lines.items():
                e = LineError.of(*ln, gt.top_x, gt.bottom_x) if ln else LineError()
                r.update({f"{name}_dtheta": e.dtheta, f"{name}_dtop": e.dtop,
                          f"{name}_dbottom": e.dbottom})
            rows.append(r)
            while todo and r["to_end_m"] <= todo[0]:
                sheet.append((i, todo.pop(0), img, mask, label, pm, lines, (gt.top_x, gt.bottom_x)))
        res.images.clear()
        if progress:
            progress(f"row-end trial {i + 1}/{trials}: {len(res.frames)} frames")
    return rows, sheet


def table(rows: list[dict]) -> list[dict]:
    """Per distance bin: frames, and for each line the mean |dtheta|, |dbottom|, |dtop| and the
    share of frames without a line [%]; plus the correlation of the mask's and the plants'
    signed heading errors (does the perception follow the plants?)."""
    out = []
    d = np.array([r["to_end_m"] for r in rows])
    for lo, hi in zip(BINS_M[:-1], BINS_M[1:]):
        sel = [r for r, x in zip(rows, d) if lo < x <= hi]
        if not sel:
            continue
        b = {"bin_m": f"{lo:g}-{hi:g}", "frames": len(sel)}
        for name in LINES:
            th = np.array([r[f"{name}_dtheta"] for r in sel], float)
            ok = np.isfinite(th)
            b[f"{name}_no_line_pct"] = float(100 * (~ok).mean())
            for q in ("dtheta", "dbottom", "dtop"):
                v = np.abs(np.array([r[f"{name}_{q}"] for r in sel], float))[ok]
                b[f"{name}_{q}"] = float(v.mean()) if v.size else math.nan
        a = np.array([r["mask_dtheta"] for r in sel], float)
        p = np.array([r["plants_dtheta"] for r in sel], float)
        ok = np.isfinite(a) & np.isfinite(p)
        b["mask_plants_corr"] = (float(np.corrcoef(a[ok], p[ok])[0, 1])
                                 if ok.sum() > 2 and a[ok].std() > 0 and p[ok].std() > 0 else math.nan)
        out.append(b)
    return out


def table_md(bins: list[dict]) -> str:
    head = "| to the end [m] | frames | " + " | ".join(
        f"{n} dtheta deg / dP px / no line %" for n in LINES) + " | mask~plants r |"
    lines = [head, "|" + "---|" * (3 + len(LINES))]
    for b in bins:
        cells = [f"{b[f'{n}_dtheta']:.2f} / {b[f'{n}_dbottom']:.2f} / {b[f'{n}_no_line_pct']:.0f}"
                 for n in LINES]
        lines.append(f"| {b['bin_m']} | {b['frames']} | " + " | ".join(cells)
                     + f" | {b['mask_plants_corr']:.2f} |")
    return "\n".join(lines) + "\n"


_COLOURS = {"loop": (255, 0, 255), "mask": (0, 0, 255), "label": (255, 128, 0),
            "plants": (0, 255, 255)}


def _sheet_error(name: str, line, true_top: float, true_bottom: float) -> str:
    if not line:
        return f"{name} -"
    e = LineError.of(*line, true_top, true_bottom)
    return f"{name} {e.dtheta:+.2f}deg {e.dbottom:+.1f}px"


def contact_sheet(sheet: list[tuple], path: Path, tile: int = 256) -> None:
    """One row per sheet frame: camera image | perception mask | true label | the row's own
    plants; true row green, the mask's scan red, the label's scan blue, the plants' line yellow,
    the loop's row magenta."""
    out = []
    for i, dist, img, mask, label, pm, lines, (gt_top, gt_bot) in sheet:
        m = np.clip(np.asarray(mask, np.float32), 0, 1) if mask.dtype != np.uint8 else mask / 255.0
        pics = [cv2.resize(img, (tile, tile), interpolation=cv2.INTER_AREA)]
        for g in (m, label / 255.0, pm / 255.0):
            g8 = (np.clip(g, 0, 1) * 255).astype(np.uint8)
            pics.append(cv2.cvtColor(cv2.resize(g8, (tile, tile), interpolation=cv2.INTER_AREA),
                                     cv2.COLOR_GRAY2BGR))
        s = tile / SCAN_SIZE
        for p in pics:
            cv2.line(p, (round(gt_top * s), 0), (round(gt_bot * s), tile - 1), (0, 255, 0), 1,
                     cv2.LINE_AA)
            for name, ln in lines.items():
                if ln is not None:
                    cv2.line(p, (round(ln[0] * s), 0), (round(ln[1] * s), tile - 1),
                             _COLOURS[name], 1, cv2.LINE_AA)
        row = np.hstack(pics)
        errs = "  ".join(_sheet_error(n, ln, gt_top, gt_bot) for n, ln in lines.items())
        cv2.putText(row, f"trial {i} {dist:.1f} m before the end   {errs}", (4, 14),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1, cv2.LINE_AA)
        out.append(row)
    if out:
        cv2.imwrite(str(path), np.vstack(out), [cv2.IMWRITE_JPEG_QUALITY, 85])


def run(scenario, trials: int, seed: int, out: str | Path, perception: str = "unet",
        law: str = "ibvs", threads: int = 1, model: str | None = None, sheet_trials: int = 3,
        progress=None) -> list[dict]:
    """``decompose`` and write frames.csv, table.md, summary.json and sheet.jpg to ``out``."""
    rows, sheet = decompose(scenario, trials, seed, perception, law, threads, model,
                            sheet_trials, progress)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    bins = table(rows)
    if rows:
        with open(out / "frames.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    (out / "table.md").write_text(table_md(bins))
    (out / "summary.json").write_text(json.dumps(
        {"scenario": scenario.name, "trials": trials, "seed": seed, "perception": perception,
         "law": law, "frames": len(rows), "bins": bins}, indent=1))
    contact_sheet(sheet, out / "sheet.jpg")
    return bins
