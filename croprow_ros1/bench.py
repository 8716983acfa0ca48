"""Benchmarks behind `croprow bench`: steady-state timings after warm-up, printed as figures."""

from __future__ import annotations

import os
import time
from pathlib import Path

import cv2
import numpy as np

from . import SCAN_SIZE
from .scan import ScanParams, triangle_scan


def synthetic_masks(n: int = 16, seed: int = 0) -> list[np.ndarray]:
    """512x512 0/1 masks with converging rows; a third of them end inside the anchor bands."""
    rng = np.random.default_rng(seed)
    masks = []
    for i in range(n):
        m = np.zeros((SCAN_SIZE, SCAN_SIZE), np.uint8)
        vx = rng.uniform(200, 312)
        top = [0, 120, 230][i % 3]
        for bottom in np.arange(-400, 900, 180) + rng.uniform(-40, 40):
            t = top / SCAN_SIZE
            x_top = vx + (bottom - vx) * t
            cv2.line(m, (int(x_top), top), (int(bottom), SCAN_SIZE - 1), 1, 6)
        masks.append(m)
    return masks


def _timed(fn, items, n: int, warmup: int = 10) -> np.ndarray:
    for i in range(warmup):
        fn(items[i % len(items)])
    ts = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn(items[i % len(items)])
        ts[i] = time.perf_counter() - t0
    return ts


def bench_scan(n: int = 500, params: ScanParams | None = None) -> dict:
    """Median time of one triangle scan + EOR scan on 512x512 float masks."""
    p = params or ScanParams()
    masks = [m.astype(np.float32) for m in synthetic_masks()]
    ts = _timed(lambda m: triangle_scan(m, p), masks, n) * 1e3
    return {"scan_ms": float(np.median(ts)), "scan_ms_p90": float(np.percentile(ts, 90)), "n": n,
            "nproc": os.cpu_count()}


def bench_perception(images: str | Path, n: int = 200, model=None, threads: int = 2,
                     backend: str = "onnx") -> dict:
    """Frames/s of segmentation, of the scan, and of read + resize + infer + scan (steady state)."""
    from .imageio import list_images, read_color
    from .segmentation.infer import load_segmenter
    from .segmentation.preprocess import postprocess, preprocess

    paths = list_images(images)
    if not paths:
        raise FileNotFoundError(f"no images in {images}")
    seg = load_segmenter(model, backend, threads)
    frames = [read_color(p) for p in paths[: min(len(paths), 64)]]
    inputs = [preprocess(f, seg.input_size) for f in frames]
    t_seg = _timed(seg.infer, inputs, n)
    masks = [postprocess(seg.infer(x)) for x in inputs[:16]]
    t_scan = _timed(triangle_scan, masks, n)

    def whole(path):
        triangle_scan(seg(read_color(path)))

    t_total = _timed(whole, paths, n)
    return {"segmentation_fps": float(1.0 / np.median(t_seg)), "scan_ms": float(np.median(t_scan) * 1e3),
            "total_fps": float(1.0 / np.median(t_total)), "total_ms": float(np.median(t_total) * 1e3),
            "n": n, "threads": threads, "backend": backend, "input_size": seg.input_size,
            "model": str(seg.path), "nproc": os.cpu_count()}
