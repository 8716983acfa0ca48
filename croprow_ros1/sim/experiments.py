"""The paper's closed-loop experiments in the simulator (`croprow sim-eval servo|exit`)."""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path

import cv2
import numpy as np

from ..control.state_machine import RowState
from ..evaluation.ground_truth import draw_ground_truth
from ..evaluation.metric import P_MAX_FIXED, THETA_MAX_FIXED
from ..perception.overlay import draw_overlay
from .loop import frame_eps, make_perception, run_bounds, run_trial
from .scenario import Scenario

FINAL_FRAMES = 20    # mean_final_eps: the last 20 frames of a trial
SETTLE_BAND = 0.05   # frames_to_settle: eps stays within 5 points of its final value


def _eps_curves(trials, tmax, pmax, fixed=False):
    out = []
    for tr in trials:
        fr = [f for f in tr.frames if f.has_truth]
        th = np.array([f.dtheta for f in fr], float)
        dp = np.array([f.dp for f in fr], float)
        out.append(frame_eps(th, dp, THETA_MAX_FIXED, P_MAX_FIXED) if fixed
                   else frame_eps(th, dp, tmax, pmax))
    return out


def _not_acquired(results) -> int:
    """Trials in which the robot never started FOLLOWING (it stood still: no good row)."""
    return int(sum(all(f.state != RowState.FOLLOWING.value for f in tr.frames) for tr in results))


def _settle(curve: np.ndarray) -> int:
    final = float(np.mean(curve[-FINAL_FRAMES:]))
    bad = np.flatnonzero(np.abs(curve - final) > SETTLE_BAND)
    return 0 if bad.size == 0 else int(bad[-1] + 1)


def write_frames_csv(results, scenario: Scenario, path: Path) -> None:
    """One line per frame of every trial: where the robot is (distance to the row's end, true
    lateral offset and heading), the state, the detection's errors against the true central row
    and its eps (the run's bounds and the fixed ones; empty where the frame has no true row)."""
    tmax, pmax = run_bounds(results)
    L = scenario.field.row_length
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["trial", "frame", "t", "s_m", "to_end_m", "state", "valid", "has_truth",
                    "dtheta_deg", "dp_px", "eps", "eps_fixed", "lateral_cm", "heading_deg",
                    "row"])
        for i, tr in enumerate(results):
            for k, f in enumerate(tr.frames):
                th, dp = np.array([f.dtheta]), np.array([f.dp])
                e = float(frame_eps(th, dp, tmax, pmax)[0]) if f.has_truth else math.nan
                ef = (float(frame_eps(th, dp, THETA_MAX_FIXED, P_MAX_FIXED)[0]) if f.has_truth
                      else math.nan)
                w.writerow([i, k, f"{f.t:.3f}", f"{f.s:.3f}", f"{L - f.s:.3f}", f.state,
                            int(f.valid), int(f.has_truth), f"{f.dtheta:.3f}", f"{f.dp:.2f}",
                            f"{e:.4f}", f"{ef:.4f}", f"{100 * f.lateral:.2f}",
                            f"{math.degrees(f.heading):.3f}", f.row])


def write_exits_csv(results, path: Path) -> None:
    """One line per trial: its end state and, for an exit on a row line, where the displacement
    after the halt came from (``loop.ExitDecomposition``: the line's offset and heading error
    against the true row at the halt, the robot's tracking error on odometry and the odometry's
    drift during the exit; cm, deg, 1/m, left +)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["trial", "final_state", "start_to_end_m", "start_lateral_cm",
                    "start_heading_deg", "line_offset_cm", "line_heading_deg", "curvature",
                    "tracking_cm", "drift_cm", "final_cm", "final_heading_deg"])
        for i, tr in enumerate(results):
            d = tr.exit
            h = math.degrees(tr.frames[-1].heading) if tr.frames else math.nan
            if d is None:
                w.writerow([i, tr.final_state] + [""] * 9 + [f"{h:.3f}"])
                continue
            w.writerow([i, tr.final_state, f"{d.start_to_end:.3f}", f"{100 * d.start_lateral:.2f}",
                        f"{math.degrees(d.start_heading):.3f}", f"{100 * d.line_offset:.2f}",
                        f"{math.degrees(d.line_heading):.3f}", f"{d.curvature:.5f}",
                        f"{100 * d.tracking:.2f}", f"{100 * d.drift:.2f}", f"{100 * d.final:.2f}",
                        f"{h:.3f}"])


def save_frames(result, out: Path, every: int = 10) -> int:
    """Overlay PNGs (camera frame, mask, detected row, true row, state) of one trial."""
    out.mkdir(parents=True, exist_ok=True)
    n = 0
    for k, (img, mask, det, gt) in enumerate(result.images):
        if k % every:
            continue
        ov = draw_overlay(img, mask, det)
        if gt is not None:
            ov = draw_ground_truth(ov, gt)
        f = result.frames[k]
        cv2.putText(ov, f"t {f.t:.1f} s  {f.state}  lateral {100 * f.lateral:+.1f} cm", (8, 40),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 2, cv2.LINE_AA)
        cam = cv2.resize(img, (ov.shape[1] * img.shape[1] // img.shape[0], ov.shape[0]))
        cv2.imwrite(str(out / f"frame_{k:04d}.png"), np.hstack([cam, ov]))
        n += 1
    return n


def servo(scenario: Scenario, trials: int, seed: int, perception: str = "unet",
          law: str = "ibvs", out: str | Path | None = None, threads: int = 1,
          model: str | None = None, progress=None, frames: int = 0) -> dict:
    per = make_perception(perception, threads, model)
    results = []
    t0 = time.perf_counter()
    for i in range(trials):
        results.append(run_trial(scenario, seed + i, per, perception, law, "servo",
                                 keep_images=frames if i == 0 else 0))
        if progress:
            progress(f"servo trial {i + 1}/{trials}: {len(results[-1].frames)} frames")
    wall = time.perf_counter() - t0
    tmax, pmax = run_bounds(results)
    curves = _eps_curves(results, tmax, pmax)
    fixed = _eps_curves(results, tmax, pmax, fixed=True)
    ok = [c for c in curves if c.size]
    lat = np.array([abs(tr.frames[-1].lateral) * 100 for tr in results])
    head = np.array([abs(math.degrees(tr.frames[-1].heading)) for tr in results])
    renders = sum(tr.renders for tr in results)
    summary = {
        "experiment": "servo", "scenario": scenario.name, "perception": perception, "law": law,
        "seed": seed, "trials": trials,
        "mean_start_eps": float(np.mean([c[0] for c in ok])) if ok else math.nan,
        "mean_final_eps": float(np.mean([np.mean(c[-FINAL_FRAMES:]) for c in ok])) if ok else math.nan,
        "mean_final_eps_fixed": float(np.mean([np.mean(c[-FINAL_FRAMES:]) for c in fixed if c.size]))
        if ok else math.nan,
        "frames_to_settle": float(np.mean([_settle(c) for c in ok])) if ok else math.nan,
        "final_lateral_cm_mean": float(lat.mean()), "final_lateral_cm_max": float(lat.max()),
        "final_heading_deg_mean": float(head.mean()), "final_heading_deg_max": float(head.max()),
        "lost_frames": int(sum(1 for tr in results for f in tr.frames if not f.valid)),
        "row_changes": int(sum(tr.frames[-1].row != tr.frames[0].row for tr in results)),
        "not_acquired": _not_acquired(results),
        "frames": int(sum(len(tr.frames) for tr in results)),
        "frames_per_trial": float(np.mean([len(tr.frames) for tr in results])),
        "eps_bounds_deg_px": [tmax, pmax],
        "render_fps": renders / max(1e-9, sum(tr.render_s for tr in results)),
        "loop_fps": sum(len(tr.frames) for tr in results) / max(1e-9, wall),
    }
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(summary, indent=1))
        _plot_servo(curves, results, summary, out / "servo.png")
        write_frames_csv(results, scenario, out / "frames.csv")
        if frames:
            save_frames(results[0], out / "frames")
    return summary


def exit_experiment(scenario: Scenario, trials: int, seed: int, perception: str = "unet",
                    law: str = "ibvs", out: str | Path | None = None, threads: int = 1,
                    model: str | None = None, progress=None, frames: int = 0) -> dict:
    per = make_perception(perception, threads, model)
    results = []
    for i in range(trials):
        results.append(run_trial(scenario, seed + i, per, perception, law, "exit",
                                 keep_images=frames if i == 0 else 0))
        if progress:
            tr = results[-1]
            f = tr.frames[-1]
            progress(f"exit trial {i + 1}/{trials}: {tr.final_state}, heading "
                     f"{math.degrees(f.heading):+.2f} deg, lateral {100 * f.lateral:+.2f} cm, "
                     f"{f.s - scenario.field.row_length:+.2f} m past the end")
    # the exit is judged after the halt: over the trials that exited and halted (a trial that
    # never acquired a row stood still at its start and is counted in not_acquired)
    done = [tr for tr in results if tr.halted and tr.final_state == RowState.HALTED.value
            and any(f.state == RowState.EXITING.value for f in tr.frames)]
    head = np.array([abs(math.degrees(tr.frames[-1].heading)) for tr in done])
    disp = np.array([abs(tr.frames[-1].lateral) * 100 for tr in done])
    past = np.array([tr.frames[-1].s - scenario.field.row_length for tr in done])

    def stat(x, f):
        return float(f(x)) if x.size else math.nan

    summary = {
        "experiment": "exit", "scenario": scenario.name, "perception": perception, "law": law,
        "seed": seed, "trials": trials,
        "halted": len(done),
        "max_heading_deg": stat(head, np.max), "mean_heading_deg": stat(head, np.mean),
        "max_displacement_cm": stat(disp, np.max), "mean_displacement_cm": stat(disp, np.mean),
        "past_row_end_m_mean": stat(past, np.mean),
        "row_changes": int(sum(tr.frames[-1].row != tr.frames[0].row for tr in results)),
        "not_acquired": _not_acquired(results),
        "final_states": sorted({tr.final_state for tr in results}),
        "lost_frames": int(sum(1 for tr in results for f in tr.frames
                               if not f.valid and f.state == RowState.FOLLOWING.value)),
        "render_fps": sum(tr.renders for tr in results) / max(1e-9, sum(tr.render_s for tr in results)),
    }
    # the decomposition (exits on a row line): the line's error, the robot's tracking, the drift
    dec = np.array([tr.exit for tr in done if tr.exit is not None], float).reshape(-1, 9)
    summary.update({
        "line_exits": int(dec.shape[0]),
        "line_offset_cm_mean": stat(np.abs(100 * dec[:, 3]), np.mean),
        "line_heading_deg_mean": stat(np.abs(np.degrees(dec[:, 4])), np.mean),
        "tracking_cm_mean": stat(np.abs(100 * dec[:, 6]), np.mean),
        "drift_cm_mean": stat(100 * dec[:, 7], np.mean),
        "bent_exits": int(np.sum(dec[:, 5] != 0.0)),
    })
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(summary, indent=1))
        write_exits_csv(results, out / "exits.csv")
        _plot_exit(done, summary, scenario, out / "exit.png")
        write_frames_csv(results, scenario, out / "frames.csv")
        if frames:
            save_frames(results[0], out / "frames")
    return summary


def _plot_servo(curves, results, summary, path: Path) -> None:
    import matplotlib  # lazy: plots only (0.8 s to import)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.5))
    n = max((len(c) for c in curves), default=0)
    for c in curves:
        ax.plot(np.arange(len(c)), c, lw=0.7, alpha=0.6)
    if n:
        stack = np.full((len(curves), n), np.nan)
        for i, c in enumerate(curves):
            stack[i, :len(c)] = c
        cnt = np.sum(np.isfinite(stack), axis=0)
        m = np.nanmean(stack, axis=0)
        sd = np.nanstd(stack, axis=0)
        x = np.arange(n)[cnt >= max(1, len(curves) // 2)]
        ax.fill_between(x, (m - sd)[x], np.minimum(1, (m + sd)[x]), color="r", alpha=0.2,
                        label="mean +- 1 std")
        ax.plot(x, m[x], "r", lw=2.2, label="mean")
    ax.set_xlabel("frame")
    ax.set_ylabel("epsilon (bounds: the run's largest errors)")
    ax.set_ylim(0, 1.02)
    ax.set_title(f"servo: {summary['trials']} trials, {summary['perception']} + {summary['law']}: "
                 f"start {summary['mean_start_eps']:.3f}, final {summary['mean_final_eps']:.3f}",
                 fontsize=9)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    for tr in results:
        s = [f.s for f in tr.frames]
        y = [100 * f.lateral for f in tr.frames]
        bx.plot(s, y, lw=0.8)
    bx.axhline(0, color="k", lw=0.5)
    bx.set_xlabel("distance along the row [m]")
    bx.set_ylabel("true lateral offset [cm]")
    bx.set_title(f"final |lateral| mean {summary['final_lateral_cm_mean']:.2f} cm, |heading| mean "
                 f"{summary['final_heading_deg_mean']:.2f} deg", fontsize=9)
    bx.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _plot_exit(results, summary, scenario, path: Path) -> None:
    import matplotlib  # lazy: plots only (0.8 s to import)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.5))
    L = scenario.field.row_length
    for tr in results:
        s = np.array([f.s for f in tr.frames])
        y = np.array([100 * f.lateral for f in tr.frames])
        sel = s > L - 3.0
        ex = np.array([f.state == RowState.EXITING.value for f in tr.frames])
        ax.plot(s[sel] - L, y[sel], lw=0.8, color="0.4")
        ax.plot((s - L)[sel & ex], y[sel & ex], lw=1.2, color="tab:orange")
        ax.plot(s[-1] - L, y[-1], "k.", ms=5)
    ax.axvline(0, color="g", lw=1, label="row end")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("distance past the row's end [m]")
    ax.set_ylabel("lateral offset from the row line [cm]")
    ax.set_title(f"paths of the {len(results)} trials that exited and halted (orange: EXITING, "
                 "dot: halt)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    h = [math.degrees(tr.frames[-1].heading) for tr in results]
    d = [100 * tr.frames[-1].lateral for tr in results]
    bx.scatter(d, h, c="tab:blue")
    bx.add_patch(plt.Rectangle((-3, -1.5), 6, 3, fill=False, ls="--", color="g",
                               label="target: 3 cm, 1.5 deg"))
    bx.set_xlabel("final lateral displacement [cm]")
    bx.set_ylabel("final heading [deg]")
    bx.set_title(f"exit: {summary['trials']} trials, {summary['perception']} + {summary['law']}, "
                 f"halted {summary['halted']}: max {summary['max_heading_deg']:.2f} deg / "
                 f"{summary['max_displacement_cm']:.2f} cm, mean {summary['mean_heading_deg']:.2f} "
                 f"deg / {summary['mean_displacement_cm']:.2f} cm", fontsize=8)
    lim = max(4.0, 1.2 * max(abs(x) for x in d)) if d else 4.0
    bx.set_xlim(-lim, lim)
    hl = max(2.0, 1.2 * max(abs(x) for x in h)) if h else 2.0
    bx.set_ylim(-hl, hl)
    bx.axhline(0, color="k", lw=0.5)
    bx.axvline(0, color="k", lw=0.5)
    bx.legend(fontsize=8)
    bx.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def summary_line(s: dict) -> str:
    if s["experiment"] == "servo":
        return (f"servo {s['perception']}+{s['law']} {s['trials']} trials: eps start "
                f"{s['mean_start_eps']:.3f} final {s['mean_final_eps']:.3f} (the run's largest "
                f"errors as bounds; fixed bounds {s['mean_final_eps_fixed']:.3f}), settle "
                f"{s['frames_to_settle']:.1f} frames, final lateral {s['final_lateral_cm_mean']:.2f}"
                f"/{s['final_lateral_cm_max']:.2f} cm, heading {s['final_heading_deg_mean']:.2f}/"
                f"{s['final_heading_deg_max']:.2f} deg (mean/max), lost {s['lost_frames']}, render "
                f"{s['render_fps']:.0f} frames/s")
    return (f"exit {s['perception']}+{s['law']} {s['trials']} trials: halted {s['halted']} "
            f"(not acquired {s['not_acquired']}), after the halt heading "
            f"{s['mean_heading_deg']:.2f}/{s['max_heading_deg']:.2f} deg, displacement "
            f"{s['mean_displacement_cm']:.2f}/{s['max_displacement_cm']:.2f} cm (mean/max)")
