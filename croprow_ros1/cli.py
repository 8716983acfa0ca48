"""The `croprow` command line: detect, evaluate, bench, train, export, simulate, sim-eval, ...

Each subcommand imports its library modules inside its handler, on purpose: `croprow --help`
starts in 0.09 s, while torch alone takes 2.3 s to import, matplotlib 0.8 s, ONNX Runtime and
OpenCV 0.35 s each (measured with `/usr/bin/time python -c "import X"` on the 2-core dev
machine), and the runtime commands (detect, bench) must work without torch installed.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

#: the steering laws of croprow_ros1.control.LAWS (not imported here: numpy at startup)
LAWS = ("ibvs", "p")


def law_name(text: str) -> str:
    """argparse type of --law: croprow_ros1.control.law_name ('plaw' is read as 'p')."""
    from .control import law_name as canonical

    return canonical(text)

CSV_HEADER = ["image", "valid", "anchor_x", "anchor_y", "bottom_x", "bottom_y", "heading_error_deg",
              "lateral_offset_px", "shifts", "eor_raw", "confidence", "tracked", "raw_valid", "raw_bottom_x",
              "eor_detected"]


def _fmt(v: float) -> str:
    return f"{v:.2f}" if math.isfinite(v) else ""


def _out_file(path) -> Path:
    """``--out`` as a file to write: a clear error when it is a folder or lies below a file."""
    out = Path(path)
    if out.is_dir():
        raise ValueError(f"--out {out} is a folder; give a file name (e.g. {out / 'rows.csv'})")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ValueError(f"--out {out}: {parent} is a file, not a folder")
            break
    return out


def _out_dir(path) -> Path:
    """``--out`` as a folder: a clear error when it is a file or lies below one."""
    out = Path(path)
    for p in (out, *out.parents):
        if p.exists():
            if not p.is_dir():
                raise ValueError(f"--out {out}: {p} is a file, not a folder")
            break
    return out


def _scan_params(a, masks: bool | None = None):
    """Scan settings: the paper's scan on mask files, the measured refit on network masks;
    ``--scan nodes`` adds the nodes' wide and near-field searches (rows at a large heading, curved
    rows). ``masks``: settings for masks (True) or network output (False) whatever --masks says."""
    from .perception.pipeline import NODES_ANCHOR_PEAKS, UNET_REFINE_PX
    from .perception.scan import ScanParams

    on_masks = a.masks is not None if masks is None else masks
    refine = a.refine_px if a.refine_px is not None else (0.0 if on_masks else UNET_REFINE_PX)
    nodes = a.scan == "nodes"
    peaks = a.anchor_peaks if a.anchor_peaks is not None else (NODES_ANCHOR_PEAKS if nodes else 1)
    return ScanParams(refine_px=refine, anchor_peaks=peaks, fallback_valid=a.paper_fallback,
                      wide_search=nodes)


def _perception(a):
    """The RowPerception for --detector, or None when --masks replaces the segmentation."""
    from .perception.pipeline import PerceptionConfig, RowPerception

    if a.masks is not None:
        return None
    if a.detector == "unet" and a.model is None:
        from .segmentation.infer import default_model

        try:
            default_model()
        except FileNotFoundError as exc:
            raise FileNotFoundError(f"the shipped U-Net model is missing ({exc}); "
                                    "train one with `croprow train`, or pass --model or --masks") from None
    return RowPerception(PerceptionConfig(detector=a.detector, model=a.model, backend=a.backend,
                                          threads=a.threads, scan=_scan_params(a)))


def _mask_perception(a, masks: bool | None = None):
    """``--scan nodes``: the nodes' scan on masks (RowPerception.detect_mask, one frame at a time);
    None for the paper's scan (``triangle_scan`` alone)."""
    from .perception.pipeline import PerceptionConfig, RowPerception

    if a.scan != "nodes":
        return None
    return RowPerception(PerceptionConfig(detector="mask", scan=_scan_params(a, masks)))


def _detect_fn(a, perception):
    """image path -> (mask or None, RowDetection); with --masks, the scan reads the mask files."""
    from .evaluation.ground_truth import binarize_label
    from .perception.imageio import find_by_stem, read_color, read_gray
    from .perception.scan import triangle_scan

    scan = _scan_params(a)
    masks = _mask_perception(a) if perception is None else None

    def detect(path: Path):
        if perception is None:
            mpath = find_by_stem(a.masks, path.stem)
            if mpath is None:
                raise FileNotFoundError(f"no mask for {path.name} in {a.masks}")
            mask = binarize_label(read_gray(mpath))
            if masks is not None:
                return mask, masks.detect_mask(mask.astype("float32"))
            return mask, triangle_scan(mask, scan)
        return perception.detect_image(read_color(path))

    return detect


def _sequence_fn(a, perception):
    """--sequence: image path -> (mask, RowDetection) through the stateful RowPerception (end-of-row
    filter and row tracking, as the row_detector node), frames in sorted order."""
    from .perception.imageio import find_by_stem, read_color, read_gray
    from .perception.pipeline import PerceptionConfig, RowPerception
    from .perception.tracking import TrackParams

    track = None if a.no_track else TrackParams()
    if perception is None:  # --masks: the scan on mask files, no segmenter
        from .evaluation.ground_truth import binarize_label

        perception = RowPerception(PerceptionConfig(detector="mask", scan=_scan_params(a), track=track))

        def detect(path: Path):
            mpath = find_by_stem(a.masks, path.stem)
            if mpath is None:
                raise FileNotFoundError(f"no mask for {path.name} in {a.masks}")
            mask = binarize_label(read_gray(mpath)).astype("float32")
            return mask, perception.process_mask(mask)

        return detect
    perception.config.track = track
    from .perception.tracking import RowTracker

    # the perception's own scan settings (--scan, --refine-px) for the re-found rows' contrast
    perception.tracker = RowTracker(track, perception.config.scan) if track is not None else None
    return lambda path: perception.process(read_color(path))


def _cmd_detect(a) -> int:
    from .perception.detection import RowDetection
    from .perception.imageio import list_images, read_color
    from .perception.overlay import draw_overlay
    from .perception.tracking import sequence_stats

    images = list_images(a.images)
    if not images:
        raise FileNotFoundError(f"no images in {a.images}")
    out = _out_file(a.out)
    perception = _perception(a)
    detect = _sequence_fn(a, perception) if a.sequence else _detect_fn(a, perception)
    out.parent.mkdir(parents=True, exist_ok=True)
    if a.overlays:
        Path(a.overlays).mkdir(parents=True, exist_ok=True)
    n_valid = 0
    raw_bottoms, bottoms = [], []
    with out.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_HEADER)
        for path in images:
            mask = None
            try:
                mask, det = detect(path)
            except (ValueError, FileNotFoundError) as exc:
                print(f"warning: {path.name}: {exc}", file=sys.stderr)
                det = RowDetection.invalid()
            if not a.sequence:  # one frame on its own: the row is the frame's own scan
                det.raw_valid, det.raw_anchor_x, det.raw_bottom_x = det.valid, det.anchor_x, det.bottom_x
            n_valid += det.valid
            bottoms.append(det.bottom_x if det.valid else math.nan)
            raw_bottoms.append(det.raw_bottom_x if det.raw_valid else math.nan)
            w.writerow([path.name, int(det.valid), _fmt(det.anchor_x), _fmt(det.anchor_y), _fmt(det.bottom_x),
                        _fmt(det.bottom_y), _fmt(det.heading_error_deg), _fmt(det.lateral_offset_px),
                        det.shifts,
                        _fmt(det.eor_raw), f"{det.confidence:.3f}", int(det.tracked), int(det.raw_valid),
                        _fmt(det.raw_bottom_x), int(det.eor_detected)])
            f.flush()  # row by row: an interrupted run keeps what it computed
            if a.overlays:
                try:
                    bgr = read_color(path)
                except ValueError:
                    continue
                import cv2

                cv2.imwrite(str(Path(a.overlays) / f"{path.stem}.png"),
                            draw_overlay(bgr, mask, det, _scan_params(a)))
    print(f"{len(images)} images, {n_valid} with a row -> {out}")
    if a.sequence:
        for name, b in (("frame's own scan", raw_bottoms), ("tracked row", bottoms)):
            s = sequence_stats(b, a.jump_px)
            print(f"{name}: {s['frames_with_row']} frames with a row, {s['jumps']} of {s['pairs']} "
                  f"neighbouring pairs with a bottom-point jump > {a.jump_px:g} px, frame-to-frame "
                  f"change median {s['median_step_px']:.1f} px, p95 {s['p95_step_px']:.1f} px")
    return 0


def _cmd_evaluate(a) -> int:
    from .evaluation.report import evaluate_dataset

    _out_dir(a.out)
    perception = _perception(a)
    detect = _detect_fn(a, perception)
    summary = evaluate_dataset(a.dataset, lambda p: detect(Path(p))[1], a.out,
                               images_per_class=a.images_per_class, progress=True)
    overall = summary.get("overall", summary)
    print(json.dumps({k: overall[k] for k in overall if not isinstance(overall[k], (dict, list))}, indent=1))
    print(f"report: {Path(a.out) / 'report.md'}")
    return 0


def _cmd_robustness(a) -> int:
    from .evaluation.robustness import run_robustness
    from .perception.pipeline import model_description

    if a.masks is not None:
        raise ValueError("robustness shifts images: --masks is not supported")
    from .perception.scan import triangle_scan

    perception = _perception(a)
    shifts = [s for s in a.shifts.split(",") if s] if a.shifts else None
    severities = tuple(int(s) for s in a.severities.split(","))
    # the same scan on each shifted image's own true label (0/1: read as mask files are)
    masks = _mask_perception(a, masks=True)
    label_scan = _scan_params(a, masks=True)
    label_fn = masks.detect_mask if masks is not None else (lambda m: triangle_scan(m, label_scan))
    res = run_robustness(a.dataset, perception.detect_image, a.out, shifts=shifts,  # (mask, row)
                         severities=severities, n=a.n, seed=a.seed, label_fn=label_fn,
                         description=f"{model_description(perception)}, {a.scan}'s scan, "
                                     f"refine {_scan_params(a).refine_px} px")
    c = res["clean"]
    print(f"clean: eps_fixed {100 * c['eps_fixed']:.2f} %, failures {100 * c['failures']:.2f} %, "
          f"median {c['theta_median']:.2f} deg / {c['offset_median']:.1f} px ({res['n_images']} images)")
    for sev, s in res["summary"].items():
        print(f"severity {sev}: mean eps_fixed {100 * s['mean_eps_fixed']:.2f} %, mean failures "
              f"{100 * s['mean_failures']:.2f} %, worst failures {100 * s['max_failures']:.2f} %, "
              f"largest drop {100 * s['max_eps_fixed_drop']:.2f} pt, worst shift {s['worst_shift']}, "
              f"mean wrong rows steered by {100 * s['mean_confident_wrong']:.2f} %; "
              f"the scan on the true labels: mean failures {100 * s['label_scan_mean_failures']:.2f} %")
    print(f"table: {Path(a.out) / 'table.md'}, plot: {Path(a.out) / 'robustness.png'}")
    return 0


def _cmd_no_row(a) -> int:
    from .evaluation.norow import make_no_row_set, score_no_row

    folder = a.images
    if folder is None:
        folder = Path(a.out) / "images"
        make_no_row_set(folder, a.field_images, n_per_kind=a.n, seed=a.seed)
    if a.masks is not None:
        raise ValueError("no-row runs the detector on images: --masks is not supported")
    perception = _perception(a)
    res = score_no_row(lambda bgr: perception.detect_image(bgr)[1], folder)
    Path(a.out).mkdir(parents=True, exist_ok=True)
    (Path(a.out) / "no_row.json").write_text(json.dumps(res, indent=1))
    print(f"{res['n']} images without a row ({folder}): {res['valid']} with a valid row")
    for t, share in res["share_valid_at_or_above"].items():
        print(f"  valid and confidence >= {t}: {100 * share:.1f} %")
    print("  per kind (valid / images): " + ", ".join(f"{k} {v['valid']}/{v['n']}"
                                                     for k, v in res["per_kind"].items()))
    return 0


def _cmd_reliability(a) -> int:
    from .evaluation.reliability import load_rows, reliability, write_report

    rows = load_rows([Path(d) / "per_image.csv" for d in a.results])
    no_row = []
    for path in a.no_row or []:
        res = json.loads(Path(path).read_text())
        no_row += [r["confidence"] for r in res["images"] if r["valid"]]
    res = reliability(rows, no_row)
    write_report(res, rows, a.out, no_row)
    print(f"{res['n_valid']} valid rows, {res['n_wrong']} wrong ({res['wrong_rule']}); "
          f"P(conf right > conf wrong) = {res['auc_right_over_wrong']:.3f}")
    for t in res["thresholds"]:
        print(f"  min_confidence {t['min_confidence']:g}: right kept {100 * t['right_kept']:.1f} %, "
              f"wrong kept {100 * t['wrong_kept']:.1f} %, no-row rows kept {t['no_row_kept']}")
    print(f"report: {Path(a.out) / 'reliability.md'}, plot: {Path(a.out) / 'reliability.png'}")
    return 0


def _cmd_bench(a) -> int:
    from .evaluation import bench

    if a.ros:
        from .nodes import bench_ros  # needs a sourced ROS workspace (rospy, roslaunch)

        return bench_ros.main(a)
    if a.stage == "eor":
        res = bench.eor_accuracy(n=a.n)
        for method, r in res.items():
            print(f"EOR {method:6s}: median {r['median_px']:.1f} px, p95 {r['p95_px']:.1f} px, "
                  f"max {r['max_px']:.1f} px over {r['n']} synthetic masks")
    elif a.stage == "arch":
        res = bench.bench_architectures(n=a.n, threads=a.threads)
        print("width | input | stem stride | output | parameters | ms | frames/s")
        for r in res:
            print(f"{r['base_width']} | {r['input_size']} | {r['stem_stride']} | {r['output_size']} | "
                  f"{r['parameters'] / 1e6:.2f} M | {r['segmentation_ms']:.2f} | {r['segmentation_fps']:.0f}")
    elif a.stage == "render":
        from .sim.bench import render_fps
        from .sim.scenario import load_scenario

        res = render_fps(n=a.n, scenario=load_scenario(a.scenario))
        print(f"simulator render {res['width']}x{res['height']}: {res['render_fps']:.0f} frames/s "
              f"(median {res['render_ms_median']:.2f} ms, p90 {res['render_ms_p90']:.2f} ms; CPU time "
              f"{res['render_cpu_ms_median']:.2f} ms = {res['render_fps_cpu']:.0f} frames/s); with "
              f"label + true row {res['render_and_truth_fps']:.0f} frames/s, {res['n']} frames, "
              "1 thread")
    elif a.stage == "scan":
        res = bench.bench_scan(n=a.n)
        print(f"triangle scan + EOR scan on 512x512 masks: median {res['scan_ms']:.3f} ms "
              f"(p90 {res['scan_ms_p90']:.3f} ms, {res['n']} runs)")
    else:
        if a.images is None:
            raise ValueError("bench needs --images DIR (or --stage scan)")
        res = bench.bench_perception(a.images, n=a.n, model=a.model, threads=a.threads,
                                     backend=a.backend)
        print(f"segmentation {res['segmentation_fps']:.1f} frames/s, scan {res['scan_ms']:.3f} ms, "
              f"total {res['total_fps']:.1f} frames/s (read + resize + infer + scan, "
              f"{res['threads']} threads, nproc {res['nproc']}; CPU {res['total_cpu_ms']:.1f} ms/frame, "
              f"load average {res['load_average'][0]:.1f} -> {res['load_average'][1]:.1f})")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(res, indent=1))
    return 0


def _augment_params(a):
    """AugmentParams with the camera-geometry options of `croprow train` (None: the default)."""
    from dataclasses import replace

    from .segmentation.dataset import AugmentParams

    p = AugmentParams()
    over = {}
    if a.aug_camera is not None:
        over["camera"] = a.aug_camera
    if a.aug_height_range is not None:
        lo, hi = a.aug_height_range
        if not 0 < lo <= 1 <= hi:
            raise SystemExit(f"--aug-height-range: need 0 < LO <= 1 <= HI, got {lo} {hi}")
        over["height_range"] = (lo, hi)
    if a.aug_max_tilt is not None:
        over["max_tilt_deg"] = a.aug_max_tilt
    if a.aug_max_roll is not None:
        over["max_roll_deg"] = a.aug_max_roll
    if a.aug_min_zoom is not None:
        if not 0 <= a.aug_min_zoom < 1:
            raise SystemExit(f"--aug-min-zoom: need 0 <= Z < 1, got {a.aug_min_zoom}")
        over["min_camera_zoom"] = a.aug_min_zoom
    # probabilities: (option, AugmentParams field)
    for flag, key in (("aug_row_end", "row_end"), ("aug_jpeg", "jpeg"),
                      ("aug_resolution", "resolution"), ("aug_sensor", "sensor")):
        value = getattr(a, flag)
        if value is not None:
            if not 0 <= value <= 1:
                raise SystemExit(f"--{flag.replace('_', '-')}: need a probability in [0, 1], "
                                 f"got {value}")
            over[key] = value
    if a.aug_jpeg_quality is not None:
        lo, hi = a.aug_jpeg_quality
        if not 1 <= lo <= hi <= 100:
            raise SystemExit(f"--aug-jpeg-quality: need 1 <= LO <= HI <= 100, got {lo} {hi}")
        over["jpeg_quality"] = (lo, hi)
    if a.aug_jpeg_scale is not None:
        if not 1 <= a.aug_jpeg_scale <= 8:
            raise SystemExit(f"--aug-jpeg-scale: need a factor in [1, 8], got {a.aug_jpeg_scale}")
        over["jpeg_scale_max"] = a.aug_jpeg_scale
    return replace(p, **over)


def _cmd_train(a) -> int:
    from .segmentation.model import UNetConfig
    from .segmentation.train import TrainConfig, train

    cfg = TrainConfig(data=a.data, val=a.val, out=a.out, epochs=a.epochs, batch_size=a.batch_size,
                      lr=a.lr, dice_weight=a.dice_weight, seed=a.seed, threads=a.threads,
                      max_minutes=a.max_minutes, init=a.init, negatives=a.negatives,
                      negative_blur=a.negative_blur, camera_hires=a.aug_camera_hires,
                      select=a.select, keep_epochs=a.keep_epochs, augment=_augment_params(a),
                      model=UNetConfig(base_width=a.width, depth=a.depth, input_size=a.input_size,
                                       stem_stride=a.stem_stride, stem_kernel=a.stem_kernel,
                                       norm=a.norm))
    result = train(cfg, resume=a.resume)
    out = Path(a.out)
    if (out / "model.pt").exists() and not a.no_export:
        from .segmentation.export import export_onnx
        from .segmentation.infer import INT8_ONNX
        from .segmentation.quantize import quantize_model

        onnx_path = export_onnx(out / "model.pt", out / "model.onnx")
        print(f"exported {onnx_path}")
        # the shipped file: the int8 model, calibrated on the first training set's frames
        calib = Path(a.data[0]) / "image"
        rec = quantize_model(onnx_path, calib, out / INT8_ONNX)
        print(f"quantized {out / INT8_ONNX} on {rec['frames']} frames of {calib} (probability "
              f"difference max {rec['max_prob_diff']:.3f}, mean {rec['mean_prob_diff']:.4f})")
    print(f"best val {result['select']} {result['best']:.4f}")
    return 0


def _cmd_export(a) -> int:
    from .segmentation.export import export_onnx

    print(f"exported {export_onnx(a.model, a.out)}")
    return 0


def _cmd_quantize(a) -> int:
    from .segmentation.quantize import quantize_model

    rec = quantize_model(a.model, a.images, a.out, n=a.n)
    print(f"quantized {a.model} -> {a.out} ({Path(a.model).stat().st_size / 1e6:.2f} -> "
          f"{Path(a.out).stat().st_size / 1e6:.2f} MB), calibrated on {rec['frames']} frames; "
          f"probability difference to the float model on them: max {rec['max_prob_diff']:.3f}, "
          f"mean {rec['mean_prob_diff']:.4f}")
    return 0


def _cmd_pseudo(a) -> int:
    from .segmentation.pseudo import make_pseudo_labels

    reasons = make_pseudo_labels(a.images, a.model, a.out, threads=a.threads,
                                 oversample_min_stem=a.oversample_min_stem, oversample=a.oversample)
    kept = reasons.get("ok", 0)
    print(f"kept {kept} of {sum(reasons.values())} images -> {a.out}; " +
          ", ".join(f"{k}: {v}" for k, v in sorted(reasons.items())))
    return 0


def _cmd_replay(a) -> int:
    from .nodes import replay  # needs a sourced ROS workspace (rospy, roslaunch)

    return replay.main(a)


def _cmd_simulate(a) -> int:
    from .sim import geometric_loop as sim

    return sim.main(a.sim_args)


def _cmd_sim_eval(a) -> int:
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from .sim import experiments
    from .sim.scenario import load_scenario

    if a.trials < 1:
        raise ValueError(f"--trials must be >= 1, got {a.trials}")
    sc = load_scenario(a.scenario)
    progress = None if a.quiet else (lambda m: print(m, file=sys.stderr, flush=True))
    if a.experiment == "field":
        from .sim import field_run

        if a.rows < 1:
            raise ValueError(f"--rows must be >= 1, got {a.rows}")
        summary = field_run.field_experiment(sc, a.trials, a.seed, a.perception, a.law, a.out,
                                             threads=a.threads, model=a.model, progress=progress,
                                             rows=a.rows, row_step=a.row_step,
                                             alternate=not a.no_alternate)
        print(json.dumps(summary, indent=1))
        print(field_run.summary_line(summary))
        return 0
    run = experiments.servo if a.experiment == "servo" else experiments.exit_experiment
    summary = run(sc, a.trials, a.seed, a.perception, a.law, a.out, threads=a.threads,
                  model=a.model, progress=progress, frames=a.frames)
    print(json.dumps(summary, indent=1))
    print(experiments.summary_line(summary))
    return 0


def _cmd_row_end(a) -> int:
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from .evaluation import row_end
    from .sim.scenario import load_scenario

    if a.trials < 1:
        raise ValueError(f"--trials must be >= 1, got {a.trials}")
    progress = None if a.quiet else (lambda m: print(m, file=sys.stderr, flush=True))
    row_end.run(load_scenario(a.scenario), a.trials, a.seed, a.out, a.perception, a.law,
                threads=a.threads, model=a.model, sheet_trials=a.sheet_trials, progress=progress)
    print((Path(a.out) / "table.md").read_text(), end="")
    print(f"frames: {Path(a.out) / 'frames.csv'}, contact sheet: {Path(a.out) / 'sheet.jpg'}")
    return 0


def _cmd_slant(a) -> int:
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from .evaluation import slant
    from .sim.scenario import load_scenario

    if a.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {a.seeds}")
    name = Path(a.scenario).stem if a.scenario else "default"
    s = slant.run(load_scenario(a.scenario), name, a.out, range(a.seed, a.seed + a.seeds),
                  a.perception, threads=a.threads, model=a.model)
    print(f"frames: {Path(a.out) / 'frames.csv'}, plot: {Path(a.out) / 'slant.png'}")
    print(slant.summary_line(name, a.perception, s))
    return 0


def _cmd_synth(a) -> int:
    from .sim.scenario import load_scenario
    from .sim.synth import synthesize

    n = synthesize(a.n, a.out, load_scenario(a.scenario), seed=a.seed, vary=not a.no_vary,
                   progress=lambda m: print(m, file=sys.stderr, flush=True), row_end=a.row_end)
    print(f"synth: {n} images and labels -> {a.out} (image/, label/)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="croprow", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)

    def detector_args(p, scan: str = "paper"):
        p.add_argument("--detector", choices=("unet", "exg"), default="unet")
        p.add_argument("--masks", type=Path, help="scan these masks (same stems) instead of segmenting")
        p.add_argument("--model", help="model folder, .onnx or (torch backend) model.pt; default: shipped")
        p.add_argument("--backend", choices=("onnx", "torch"), default="onnx")
        p.add_argument("--threads", type=int, default=2, help="inference threads")
        p.add_argument("--refine-px", type=float, default=None,
                       help="refit the scanned row to mask pixels within this band [px]; 0: the paper's "
                            "scan; default: 4 on network masks, 0 on --masks files")
        p.add_argument("--anchor-peaks", type=int, default=None,
                       help="scan from this many anchor peaks: another peak's line replaces the "
                            "argmax anchor's when it is strong and more central (1: the paper's "
                            "argmax anchor; default: 1 with --scan paper, 2 with --scan nodes)")
        p.add_argument("--paper-fallback", action="store_true",
                       help="the paper's scoring: the fallback row when every anchor band fails "
                            "(shifts = 3) counts as a detection (default: it is never valid)")
        p.add_argument("--scan", choices=("paper", "nodes"), default=scan,
                       help="'paper': the triangle scan (with --refine-px); 'nodes': the row_detector "
                            "node's, which adds the wide search (rows at a large heading) and the "
                            "near-field search (curved rows) where it finds no good row, each image "
                            "on its own as when the node acquires a row (no track; --sequence: "
                            f"the node's tracking) (default: {scan})")

    d = sub.add_parser("detect", help="detect the central crop row in a folder of images")
    d.add_argument("--images", required=True, type=Path)
    detector_args(d)
    d.add_argument("--out", required=True, help="CSV file")
    d.add_argument("--overlays", help="folder for overlay PNGs")
    d.add_argument("--sequence", action="store_true",
                   help="the sorted folder is consecutive frames of one camera: end-of-row filter and "
                        "row tracking as in the row_detector node; prints flips and jitter")
    d.add_argument("--no-track", action="store_true", help="with --sequence: no row tracking")
    d.add_argument("--jump-px", type=float, default=100.0,
                   help="with --sequence: a bottom-point change above this between frames is a flip [px]")
    d.set_defaults(func=_cmd_detect)

    v = sub.add_parser("evaluate", help="epsilon score of a detector on a CRDLD-layout folder")
    v.add_argument("--dataset", required=True, type=Path, help="folder with image/ and label/")
    detector_args(v)
    v.add_argument("--images-per-class", type=int, help="K images per data class (CRDLD v2.1: 10)")
    v.add_argument("--out", required=True, help="output folder for tables, plots and report.md")
    v.set_defaults(func=_cmd_evaluate)

    r = sub.add_parser("robustness",
                       help="shift benchmark: epsilon under the documented shift suite, 3 severities")
    r.add_argument("--dataset", required=True, type=Path, help="folder with image/ and label/")
    detector_args(r, scan="nodes")  # a failure is the robot's: the scan it runs
    r.add_argument("--out", required=True, help="output folder (table.md, results.json, robustness.png)")
    r.add_argument("--n", type=int, help="score this many images spread over the set (default: all)")
    r.add_argument("--shifts",
                   help="comma-separated subset of the suite (default: all; see docs/perception.md)")
    r.add_argument("--severities", default="1,2,3", help="comma-separated severities (default 1,2,3)")
    r.add_argument("--seed", type=int, default=0, help="places the random parts (cast shadows, noise)")
    r.set_defaults(func=_cmd_robustness)

    nr = sub.add_parser("no-row", help="how often a row is reported on images without rows")
    nr.add_argument("--out", required=True, help="output folder (images/ when generated, no_row.json)")
    nr.add_argument("--images", type=Path, help="score this folder instead of generating the set")
    nr.add_argument("--field-images", type=Path,
                    help="field frames for the turned and blurred kinds (e.g. CRDLD v1 val/image)")
    nr.add_argument("--n", type=int, default=8, help="images per kind")
    nr.add_argument("--seed", type=int, default=0)
    detector_args(nr)
    nr.set_defaults(func=_cmd_no_row)

    rl = sub.add_parser("reliability", help="error against confidence from robustness runs")
    rl.add_argument("--results", nargs="+", required=True, help="croprow robustness output folders")
    rl.add_argument("--no-row", nargs="*", help="no_row.json files of croprow no-row")
    rl.add_argument("--out", required=True)
    rl.set_defaults(func=_cmd_reliability)

    b = sub.add_parser("bench", help="benchmark the scan or the whole perception")
    b.add_argument("--stage", choices=("scan", "eor", "arch", "render", "all"), default="all",
                   help="scan: scan timing; eor: end-of-row accuracy of both EOR methods; "
                        "arch: U-Net architectures' inference speed; render: the simulator's "
                        "renderer (--scenario); all: the whole perception")
    b.add_argument("--scenario", help="render: scenario YAML (default: the paper's field)")
    b.add_argument("--images", type=Path, help="images for the perception benchmark")
    b.add_argument("--n", type=int, default=200, help="timed frames (after warm-up)")
    b.add_argument("--model", help="model folder or .onnx; default: shipped")
    b.add_argument("--backend", choices=("onnx", "torch"), default="onnx")
    b.add_argument("--threads", type=int, default=2)
    b.add_argument("--json", help="write the figures to this JSON file")
    b.add_argument("--ros", action="store_true",
                   help="the launched ROS pipeline on a private master: image->crop_row and "
                        "image->cmd_vel latency, topic rates, drops, CPU and RSS per node")
    b.add_argument("--bag", help="--ros: replay the camera frames of this bag (default: one written "
                                 "from the field frames in test/fixtures)")
    b.add_argument("--rate", type=float, default=15.0, help="--ros: camera rate [Hz]")
    b.add_argument("--size", default="640x480", help="--ros: frame size WxH of the default bag")
    b.add_argument("--seconds", type=float, default=20.0, help="--ros: measured time [s]")
    b.add_argument("--compressed", action="store_true",
                   help="--ros: JPEG sensor_msgs/CompressedImage frames instead of raw bgr8")
    b.add_argument("--law", type=law_name, choices=LAWS, default="ibvs",
                   help="--ros: steering law ('plaw' is read as 'p')")
    b.add_argument("--in-process", action="store_true",
                   help="--ros: launch with segmentation_node:=false (the U-Net in row_detector)")
    b.set_defaults(func=_cmd_bench)

    t = sub.add_parser("train", help="train the crop-row U-Net on CRDLD-layout folders")
    t.add_argument("--data", nargs="+", required=True, help="training folders with image/ and label/")
    t.add_argument("--val", required=True, help="validation folder with image/ and label/")
    t.add_argument("--out", required=True, help="output folder (models/NAME)")
    t.add_argument("--epochs", type=int, default=30)
    t.add_argument("--batch-size", type=int, default=8)
    t.add_argument("--lr", type=float, default=2e-3)
    t.add_argument("--dice-weight", type=float, default=0.5)
    t.add_argument("--width", type=int, default=16, help="base width of the U-Net")
    t.add_argument("--depth", type=int, default=4)
    t.add_argument("--input-size", type=int, default=256)
    t.add_argument("--stem-stride", type=int, default=2, choices=(1, 2))
    t.add_argument("--stem-kernel", type=int, default=4, choices=(3, 4))
    t.add_argument("--norm", choices=("image", "fixed"), default="image",
                   help="input normalisation: per-image channel standardisation (image) or fixed")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--threads", type=int, default=2)
    t.add_argument("--max-minutes", type=float, default=0.0, help="stop after this wall time")
    t.add_argument("--init", help="start from the weights of this model.pt (fine-tuning)")
    t.add_argument("--negatives", type=float, default=0.1,
                   help="per epoch, this share of images without a row (turned frames, textures), "
                        "with empty labels")
    t.add_argument("--negative-blur", type=float, default=0.0,
                   help="share of those negatives that are training frames blurred far out of focus "
                        "(default 0)")
    t.add_argument("--select", choices=("eps_fixed", "eps_paper"), default="eps_fixed",
                   help="keep the epoch with the best val eps_fixed (default) or eps_paper")
    t.add_argument("--keep-epochs", action="store_true",
                   help="also save every epoch's weights as OUT/epoch_N.pt")
    t.add_argument("--aug-camera", type=float,
                   help="probability of the camera height / tilt / roll augmentation (default 0.5)")
    t.add_argument("--aug-height-range", type=float, nargs=2, metavar=("LO", "HI"),
                   help="camera height factors of that augmentation, log-uniform (default 0.7 1.6)")
    t.add_argument("--aug-max-tilt", type=float,
                   help="largest downward tilt change of that augmentation [deg] (default 7)")
    t.add_argument("--aug-max-roll", type=float, help="largest roll of that augmentation [deg] (default 7)")
    t.add_argument("--aug-camera-hires", action="store_true",
                   help="warp the camera-pose augmentation on a 2x copy of each frame, then resize "
                        "(a lower / steeper camera's view as sharp as a real one; more memory)")
    t.add_argument("--aug-min-zoom", type=float,
                   help="redraw camera poses whose view would use less than this share of the "
                        "recorded image's side (a low camera pitched down sees ground the recording "
                        "never held; default 0: no redraw)")
    t.add_argument("--aug-row-end", type=float,
                   help="probability that the rows end in view: bare ground above a random image "
                        "row, label cleared there (default 0)")
    t.add_argument("--aug-jpeg", type=float, help="probability of JPEG compression (default 0.3)")
    t.add_argument("--aug-jpeg-quality", type=int, nargs=2, metavar=("LO", "HI"),
                   help="JPEG quality range of that augmentation, uniform (default 8 90)")
    t.add_argument("--aug-jpeg-scale", type=float,
                   help="compress at a random 1-x times the training size, then scale back: a "
                        "camera's JPEG at its own resolution (default 1: at the training size)")
    t.add_argument("--aug-resolution", type=float,
                   help="probability of a lower sensor resolution, 30-90 %% of the side (default 0.25)")
    t.add_argument("--aug-sensor", type=float,
                   help="probability of another camera's transport chain: the frame delivered at "
                        "0.45-2 x the training size, aspect 0.5-1.3, JPEG-compressed at that size "
                        "(quality 10-90, probability 0.8) and resized back; replaces --aug-resolution "
                        "and --aug-jpeg for that sample (default 0)")
    t.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    t.add_argument("--no-export", action="store_true",
                   help="skip the ONNX export and its int8 version at the end")
    t.set_defaults(func=_cmd_train)

    q = sub.add_parser("pseudo-label", help="pseudo-label unlabelled images with a model (self-training)")
    q.add_argument("--images", required=True, type=Path)
    q.add_argument("--model", help="model folder or .onnx; default: shipped")
    q.add_argument("--out", required=True, help="output folder (image/, label/)")
    q.add_argument("--threads", type=int, default=2)
    q.add_argument("--oversample-min-stem", type=int, help="write kept images with stem >= this ...")
    q.add_argument("--oversample", type=int, default=1, help="... this many times (e.g. v2 maize: 1075, 4)")
    q.set_defaults(func=_cmd_pseudo)

    s = sub.add_parser("simulate", help="closed-loop row following and exit trials (unicycle + camera model)",
                       add_help=False)
    s.add_argument("sim_args", nargs=argparse.REMAINDER, help="options of croprow_ros1.sim.geometric_loop")
    s.set_defaults(func=_cmd_simulate)

    se = sub.add_parser("sim-eval", help="closed-loop experiments in the rendered field simulator")
    se.add_argument("experiment", choices=("servo", "exit", "field"),
                    help="servo: row following from random starts; exit: follow, exit, halt; "
                         "field: a field plan of --rows rows with headland turns (summary.json, "
                         "field.png)")
    se.add_argument("--trials", type=int, default=20)
    se.add_argument("--seed", type=int, default=0)
    se.add_argument("--scenario", help="scenario YAML (default: straight 6 m sugar-beet rows)")
    se.add_argument("--perception", choices=("unet", "oracle"), default="unet",
                    help="unet: the shipped model (as the nodes); oracle: the true label mask")
    se.add_argument("--law", type=law_name, choices=LAWS, default="ibvs",
                    help="steering law: ibvs (ViSP) or p (the paper's P law; 'plaw' is read as 'p')")
    se.add_argument("--model", help="model folder or .onnx for --perception unet; default: shipped")
    se.add_argument("--threads", type=int, default=1, help="inference threads")
    se.add_argument("--out", required=True,
                    help="output folder (summary.json, servo.png / exit.png / field.png)")
    se.add_argument("--rows", type=int, default=6, help="field: rows of the field plan")
    se.add_argument("--row-step", type=int, default=1,
                    help="field: rows to the next row at the first turn, + left, - right")
    se.add_argument("--no-alternate", action="store_true",
                    help="field: every turn to the same side (default: serpentine)")
    se.add_argument("--quiet", action="store_true", help="no per-trial progress on stderr")
    se.add_argument("--frames", type=int, default=0,
                    help="keep the first N frames of trial 1 and write every 10th as an overlay "
                         "PNG to OUT/frames/")
    se.set_defaults(func=_cmd_sim_eval)

    re_ = sub.add_parser("row-end", help="row-end perception decomposed: per frame of sim servo "
                         "trials, the loop's row, the mask's own scan, the scan on the true label "
                         "and the line of the row's own plants against the true row, by distance "
                         "to the row's end (table.md, frames.csv, sheet.jpg)")
    re_.add_argument("--trials", type=int, default=20)
    re_.add_argument("--seed", type=int, default=0)
    re_.add_argument("--scenario", help="scenario YAML (default: straight 6 m sugar-beet rows)")
    re_.add_argument("--perception", choices=("unet", "oracle"), default="unet")
    re_.add_argument("--law", type=law_name, choices=LAWS, default="ibvs")
    re_.add_argument("--model", help="model folder or .onnx for --perception unet; default: shipped")
    re_.add_argument("--threads", type=int, default=1, help="inference threads")
    re_.add_argument("--sheet-trials", type=int, default=3,
                     help="trials shown on the contact sheet (3, 2.5, 2 and 1.5 m before the end)")
    re_.add_argument("--quiet", action="store_true", help="no per-trial progress on stderr")
    re_.add_argument("--out", required=True, help="output folder")
    re_.set_defaults(func=_cmd_row_end)

    sl = sub.add_parser("slant", help="how the perception reads the row's direction and offset "
                        "at base_link as the robot stands turned against it (sim frames at "
                        "headings -8..8 deg and offsets -5..5 cm): gain and bias of the reading "
                        "(frames.csv, summary.json, slant.png)")
    sl.add_argument("--scenario", help="scenario YAML (default: straight 6 m sugar-beet rows)")
    sl.add_argument("--seed", type=int, default=0, help="first field seed")
    sl.add_argument("--seeds", type=int, default=4, help="fields (seeds) measured")
    sl.add_argument("--perception", choices=("unet", "oracle"), default="unet")
    sl.add_argument("--model", help="model folder or .onnx for --perception unet; default: shipped")
    sl.add_argument("--threads", type=int, default=1, help="inference threads")
    sl.add_argument("--out", required=True, help="output folder")
    sl.set_defaults(func=_cmd_slant)

    sy = sub.add_parser("synth", help="render a CRDLD-layout data set (image/, label/) in the simulator")
    sy.add_argument("--n", type=int, required=True, help="number of images")
    sy.add_argument("--scenario", help="scenario YAML (the base of the variations)")
    sy.add_argument("--seed", type=int, default=0)
    sy.add_argument("--no-vary", action="store_true",
                    help="render the scenario as given (default: vary crop, spacing, soil, light, ...)")
    sy.add_argument("--row-end", type=float, default=0.0,
                    help="share of frames near and past the rows' end (3 m before to 2 m past it, "
                         "heading +-25 deg), bare headland with an empty label kept (default 0)")
    sy.add_argument("--out", required=True, help="output folder")
    sy.set_defaults(func=_cmd_synth)

    r = sub.add_parser("replay", help="replay a bag (default: CRDLD v2 fixture frames, compressed) "
                                      "through the launched ROS pipeline: overlay contact sheet, "
                                      "GIF and a timeline plot")
    r.add_argument("--out", required=True, help="output folder")
    r.add_argument("--bag", help="bag with sensor_msgs/Image or CompressedImage (+ CameraInfo)")
    r.add_argument("--rate", type=float, default=10.0, help="camera rate [Hz]")
    r.add_argument("--repeat", type=int, default=5,
                   help="hold each bag frame for this many camera frames (scene for repeat/rate s)")
    r.add_argument("--loops", type=int, default=1, help="play the bag this many times")
    r.add_argument("--law", type=law_name, choices=LAWS, default="ibvs",
                   help="steering law ('plaw' is read as 'p')")
    r.add_argument("--rviz-screenshot", help="also run rviz under Xvfb and save a screenshot (PNG)")
    r.set_defaults(func=_cmd_replay)

    e = sub.add_parser("export", help="export a checkpoint (model.pt) to ONNX")
    e.add_argument("--model", required=True, help="model.pt written by train")
    e.add_argument("--out", required=True, help="X.onnx")
    e.set_defaults(func=_cmd_export)

    q = sub.add_parser("quantize", help="int8 version of an exported ONNX model (static "
                                        "quantisation calibrated on training frames)")
    q.add_argument("--model", required=True, help="float X.onnx written by export / train")
    q.add_argument("--images", required=True, help="calibration frames (training images)")
    q.add_argument("--out", required=True, help="int8 Y.onnx")
    q.add_argument("--n", type=int, default=64, help="calibration frames, spread over the folder")
    q.set_defaults(func=_cmd_quantize)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (FileNotFoundError, ValueError) as exc:
        print(f"croprow {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
