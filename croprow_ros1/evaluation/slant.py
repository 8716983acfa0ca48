"""How the perception reads a row's direction as the robot turns against it (`croprow slant`).

Rendered frames of a scenario's field, the robot standing ``ALONG_M`` into the central row at a
grid of headings against it and lateral offsets, one frame per pose (the perception reset: the
frame's own detection, no track). Per frame the detected row line on the ground at base_link
(``row_in_base_link``, the geometry the state machine's line exit and entry test use) against
the true one: the row's heading -h and its lateral offset -l / cos h at base_link for a robot l
left of the row turned h. Least squares per quantity: measured = gain x true + bias; a perfect
reading has gain 1 and bias 0. A heading gain below 1 (the row read less slanted than it lies)
turns the rows seen by a robot still turning onto its row with the robot, and a lateral gain
below 1 moves them with it: over a short span the line exit's parabola reads a straight row as
bent (docs/perception.md "Reading the row at base_link"). Frames without a row, and rows more
than half a row spacing off the true one (a neighbour), are counted and left out of the fit.
Straight rows: a bent row's straight image line is a chord, off its tangent by the bend
(``bent_row_reading``).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from ..control.headland_turn import row_in_base_link

#: [m] along the central row where the robot stands (the row's start is 0)
ALONG_M = 2.0
#: the default grid: robot headings against the row [deg] and lateral offsets [m]
HEADINGS_DEG = tuple(float(h) for h in range(-8, 9, 2))
LATERALS_M = (-0.05, 0.0, 0.05)


def true_row_in_base_link(lateral: float, heading: float) -> tuple[float, float]:
    """The true row line at base_link (lateral offset [m], heading [rad]) for a robot
    ``lateral`` left of a straight row, turned ``heading`` against it."""
    return -lateral / math.cos(heading), -heading


def measure(scenario, seeds, perception: str = "unet", headings_deg=HEADINGS_DEG,
            laterals=LATERALS_M, threads: int = 1, model: str | None = None) -> list[dict]:
    """One record per (seed, heading, lateral): the true and the detected row at base_link
    (``det_*`` NaN without a row on the ground)."""
    from ..sim.field import Field  # lazy: the simulator is not the runtime's
    from ..sim.loop import make_perception
    from ..sim.render import Camera, Renderer

    per = make_perception(perception, threads, model)
    cam = Camera(scenario.camera)
    rows = []
    for seed in seeds:
        fld = Field(scenario.field, seed=seed)
        ren = Renderer(fld, cam, seed=seed)
        for hd in headings_deg:
            for lat in laterals:
                per.reset()
                pose = fld.start_pose(lat, math.radians(hd), ALONG_M)
                if perception == "unet":
                    _, det = per.process(ren.render(pose))
                else:
                    det = per.process_mask(ren.label(pose))
                _, lat_true, head_true = fld.pose_in_row(pose)
                t_lat, t_head = true_row_in_base_link(lat_true, head_true)
                got = row_in_base_link(det, cam.scan_intrinsics, cam.mounting) if det.valid else None
                d_lat, d_head = got if got is not None else (math.nan, math.nan)
                rows.append({"seed": seed, "heading_deg": hd, "lateral_m": lat,
                             "true_lateral_m": t_lat, "true_heading_deg": math.degrees(t_head),
                             "det_lateral_m": d_lat, "det_heading_deg": math.degrees(d_head),
                             "confidence": float(det.confidence)})
    return rows


def in_fit(r: dict, row_spacing: float) -> bool:
    """A frame with a row within half a ``row_spacing`` of the true one (not a neighbour)."""
    return (math.isfinite(r["det_lateral_m"])
            and abs(r["det_lateral_m"] - r["true_lateral_m"]) <= row_spacing / 2)


def fit(rows: list[dict], row_spacing: float) -> dict:
    """gain, bias and the residual's standard deviation of the heading [deg] and the lateral
    offset [m], over the frames ``in_fit``."""
    ok = [r for r in rows if in_fit(r, row_spacing)]
    out = {"frames": len(rows), "no_row": sum(not math.isfinite(r["det_lateral_m"]) for r in rows),
           "other_row": sum(math.isfinite(r["det_lateral_m"]) for r in rows) - len(ok)}
    for q in ("heading_deg", "lateral_m"):
        x = np.array([r["true_" + q] for r in ok])
        y = np.array([r["det_" + q] for r in ok])
        if len(ok) < 3 or float(np.ptp(x)) <= 0.0:
            out[q] = {"gain": math.nan, "bias": math.nan, "residual_sd": math.nan}
            continue
        gain, bias = np.polyfit(x, y, 1)
        out[q] = {"gain": float(gain), "bias": float(bias),
                  "residual_sd": float(np.std(y - (gain * x + bias)))}
    return out


def summary_line(name: str, perception: str, s: dict) -> str:
    h, lat = s["heading_deg"], s["lateral_m"]
    return (f"slant {name} {perception}: heading gain {h['gain']:.3f} bias {h['bias']:+.2f} deg "
            f"(sd {h['residual_sd']:.2f}), lateral gain {lat['gain']:.3f} bias "
            f"{100 * lat['bias']:+.2f} cm (sd {100 * lat['residual_sd']:.2f}); "
            f"{s['no_row']} of {s['frames']} frames without a row, {s['other_row']} another row")


def plot(rows: list[dict], s: dict, title: str, row_spacing: float, path: Path) -> None:
    """Detected against true, per quantity, with the fit and the line of a perfect reading;
    frames left out of the fit (another row) in grey."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.8))
    used = [in_fit(r, row_spacing) for r in rows]
    for ax, q, unit, k in ((axes[0], "heading_deg", "deg", 1.0),
                           (axes[1], "lateral_m", "cm", 100.0)):
        x = np.array([r["true_" + q] for r in rows]) * k
        y = np.array([r["det_" + q] for r in rows]) * k
        m = np.array(used)
        ax.scatter(x[m], y[m], s=12, alpha=0.6, label="frames")
        if (~m).any():
            ax.scatter(x[~m], y[~m], s=12, c="0.6", marker="x",
                       label="another row or none (not fitted)")
        lim = [float(np.min(x)), float(np.max(x))]
        ax.plot(lim, lim, "k--", lw=1, label="perfect reading")
        g, b = s[q]["gain"], s[q]["bias"]
        if math.isfinite(g):
            ax.plot(lim, [g * v + b * k for v in lim], "r-", lw=1.5,
                    label=f"fit: gain {g:.3f}, bias {b * k:+.2f} {unit}")
        if m.any():
            pad = 0.25 * (lim[1] - lim[0])
            ax.set_ylim(min(lim[0], float(y[m].min())) - pad, max(lim[1], float(y[m].max())) + pad)
        ax.set_xlabel(f"true row at base_link: {q.split('_')[0]} [{unit}]")
        ax.set_ylabel(f"detected [{unit}]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def run(scenario, name: str, out: str | Path, seeds, perception: str = "unet",
        headings_deg=HEADINGS_DEG, laterals=LATERALS_M, threads: int = 1,
        model: str | None = None) -> dict:
    """Measure, fit and write ``frames.csv``, ``summary.json`` and ``slant.png`` under ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = measure(scenario, seeds, perception, headings_deg, laterals, threads, model)
    s = fit(rows, scenario.field.row_spacing)
    s.update(scenario=name, perception=perception, seeds=list(seeds),
             headings_deg=list(headings_deg), laterals_m=list(laterals), along_m=ALONG_M)
    with open(out / "frames.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (out / "summary.json").write_text(json.dumps(s, indent=1))
    plot(rows, s, summary_line(name, perception, s).replace("; ", "\n", 1),
         scenario.field.row_spacing, out / "slant.png")
    return s
