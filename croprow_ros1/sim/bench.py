"""Renderer speed: `croprow bench --stage render` (frames/s at the scenario's resolution)."""

from __future__ import annotations

import math
import time

import numpy as np

from .field import Field
from .render import Camera, Renderer
from .scenario import Scenario


def render_fps(n: int = 200, scenario: Scenario | None = None, seed: int = 0) -> dict:
    """Render ``n`` frames along the row (after 10 warm-up frames); frames/s of the image alone
    (wall clock, and by the thread's CPU time, which a loaded machine does not inflate) and of
    image + label + true row."""
    sc = scenario or Scenario()
    fld = Field(sc.field, seed=seed)
    ren = Renderer(fld, Camera(sc.camera), seed=seed)
    L = sc.field.row_length
    poses = [fld.start_pose(0.05 * math.sin(k / 7.0), math.radians(5 * math.sin(k / 11.0)),
                            (L - 1.0) * k / max(1, n - 1)) for k in range(n)]
    for p in poses[:10]:
        ren.render(p)
    t, cpu = [], []
    for p in poses:
        t0, c0 = time.perf_counter(), time.thread_time()
        ren.render(p)
        t.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
    g = []
    for p in poses:
        t0 = time.perf_counter()
        ren.label(p)
        ren.true_row(p)
        g.append(time.perf_counter() - t0)
    t, g, cpu = np.array(t), np.array(g), np.array(cpu)
    return {"n": n, "width": sc.camera.width, "height": sc.camera.height,
            "render_ms_median": float(np.median(t) * 1e3), "render_ms_p90": float(np.percentile(t, 90) * 1e3),
            "render_fps": float(n / t.sum()),
            "render_cpu_ms_median": float(np.median(cpu) * 1e3),
            "render_fps_cpu": float(n / max(1e-9, cpu.sum())), "truth_ms_median": float(np.median(g) * 1e3),
            "render_and_truth_fps": float(n / (t.sum() + g.sum()))}
