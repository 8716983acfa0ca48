"""Benchmarks behind `croprow bench`: steady-state timings after warm-up, printed as figures."""

from __future__ import annotations

import os
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from ..perception.imageio import list_images, read_color
from ..perception.pipeline import PerceptionConfig
from ..perception.scan import ScanParams, triangle_scan
from ..segmentation.infer import load_segmenter
from ..segmentation.preprocess import postprocess, preprocess
from .synthetic import draw_rows, noisy_sequence_mask


def synthetic_masks(n: int = 16, seed: int = 0) -> list[np.ndarray]:
    """512x512 0/1 masks with converging rows; two thirds of them end inside the anchor bands."""
    rng = np.random.default_rng(seed)
    return [draw_rows(rng.uniform(220, 290), rng.uniform(220, 290), rng.uniform(150, 230),
                      rng.uniform(-400, -150), y_end=[0, 120, 230][i % 3]) for i in range(n)]


def eor_accuracy(n: int = 300, seed: int = 0) -> dict:
    """End-of-row error [px] of both EOR methods on noisy synthetic masks whose rows end at a known row."""
    rng = np.random.default_rng(seed)
    errors: dict[str, list[float]] = {"argmax": [], "edge": []}
    for _ in range(n):
        y_end = int(rng.uniform(66, 300))
        m = noisy_sequence_mask(rng, y_end)
        for method, errs in errors.items():
            det = triangle_scan(m, ScanParams(eor_method=method))
            if det.shifts >= 1:
                errs.append(abs(det.eor_raw - y_end))
    return {k: {"n": len(v), "median_px": float(np.median(v)), "p95_px": float(np.percentile(v, 95)),
                "max_px": float(np.max(v))} for k, v in errors.items()}


WARMUP = 10  # untimed calls before each timed loop (ORT's first runs allocate)


def _timed(fn, items, n: int, warmup: int = WARMUP) -> np.ndarray:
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
    """Frames/s of segmentation, of the scan, and of read + resize + infer + scan (steady state).

    Wall-clock figures depend on what else runs: the 1-minute load average before and after the
    whole-pipeline loop and its CPU time per frame (all threads) come with them."""
    paths = list_images(images)
    if not paths:
        raise FileNotFoundError(f"no images in {images}")
    scan = PerceptionConfig().scan  # the scan settings the U-Net perception runs with
    seg = load_segmenter(model, backend, threads)
    frames = [read_color(p) for p in paths[: min(len(paths), 64)]]
    inputs = [preprocess(f, seg.input_size, seg.norm) for f in frames]
    t_seg = _timed(seg.infer, inputs, n)
    masks = [postprocess(seg.infer(x)) for x in inputs[:16]]
    t_scan = _timed(lambda m: triangle_scan(m, scan), masks, n)

    def whole(path):
        triangle_scan(seg(read_color(path)), scan)

    load0 = os.getloadavg()[0]
    cpu0 = time.process_time()
    t_total = _timed(whole, paths, n)
    cpu_ms = (time.process_time() - cpu0) / (n + WARMUP) * 1e3  # all threads; warm-up included
    return {"load_average": [load0, os.getloadavg()[0]], "total_cpu_ms": float(cpu_ms),
            "segmentation_fps": float(1.0 / np.median(t_seg)), "scan_ms": float(np.median(t_scan) * 1e3),
            "total_fps": float(1.0 / np.median(t_total)), "total_ms": float(np.median(t_total) * 1e3),
            "n": n, "threads": threads, "backend": backend, "input_size": seg.input_size,
            "model": str(seg.path), "nproc": os.cpu_count()}


#: (base width, input size, stem stride) of the architectures `croprow bench --stage arch` times.
ARCHITECTURES = ((16, 256, 1), (8, 256, 1), (24, 256, 2), (16, 256, 2), (12, 256, 2), (8, 256, 2),
                 (16, 192, 2), (16, 320, 2))


def bench_architectures(n: int = 100, threads: int = 2, archs=ARCHITECTURES) -> list[dict]:
    """ONNX Runtime frames/s of untrained U-Nets (speed does not depend on the weights; needs torch)."""
    import onnxruntime as ort  # lazy, as torch: only this benchmark needs both
    import torch  # lazy: training-only dependency (the runtime never imports it)

    from ..segmentation.model import UNet, UNetConfig, count_parameters

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for width, size, stride in archs:
            cfg = UNetConfig(base_width=width, input_size=size, stem_stride=stride)
            model = UNet(cfg).eval()
            path = f"{tmp}/m.onnx"
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                torch.onnx.export(model, torch.zeros(1, 3, size, size), path, opset_version=17, dynamo=False)
            so = ort.SessionOptions()
            so.intra_op_num_threads, so.inter_op_num_threads = threads, 1
            sess = ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])
            name = sess.get_inputs()[0].name
            x = np.random.default_rng(0).standard_normal((1, 3, size, size)).astype(np.float32)
            ts = _timed(lambda feed, s=sess: s.run(None, feed), [{name: x}], n)
            rows.append({"base_width": width, "input_size": size, "stem_stride": stride,
                         "output_size": cfg.output_size, "parameters": count_parameters(model),
                         "segmentation_ms": float(np.median(ts) * 1e3),
                         "segmentation_fps": float(1 / np.median(ts))})
    return rows
