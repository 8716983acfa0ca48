#!/usr/bin/env python3
"""Measure the state machine's defaults that need data: ``min_confidence`` and
``exit_confirm_frames`` (docs/control.md "Defaults by measurement"). Not part of the test suite.

confidence: the default perception (shipped U-Net, triangle scan) on a labelled CRDLD-layout
folder; each valid row is *right* when |dtheta| <= 5 deg and |dP| <= 25 px against the label's
central row, else *wrong*; negatives are images without rows (each image cut into 32 px tiles and
shuffled; uniform noise; a flat soil colour). For each threshold c: the share of right rows kept,
wrong rows kept and negatives kept (valid, not the fallback anchor, confidence >= c).

confirm: the same perception with its end-of-row filter over an image *sequence* in name order
(mid-row frames: every exit there is false); for k = 1..6 consecutive in-band frames (shifts >= 1)
the number of false exits per 1000 frames.

    tools/measure_safety_defaults.py --labelled /work/shared/data/crdld_v1/val \
        --sequence /work/shared/data/crdld_v2_unlabeled/image --threads 1
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

THRESHOLDS = (0.0, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5)


def negatives(img: np.ndarray, rng: np.random.Generator) -> list[np.ndarray]:
    h, w = img.shape[:2]
    t = 32
    tiles = [img[y:y + t, x:x + t] for y in range(0, h - t + 1, t) for x in range(0, w - t + 1, t)]
    order = rng.permutation(len(tiles))
    per_row = w // t
    rows = [np.concatenate([tiles[i] for i in order[r * per_row:(r + 1) * per_row]], axis=1)
            for r in range(len(tiles) // per_row)]
    scrambled = np.concatenate(rows, axis=0)
    noise = rng.integers(0, 256, img.shape, dtype=np.uint8)
    soil = np.full_like(img, (60, 80, 110)) + rng.integers(0, 12, img.shape, dtype=np.uint8)
    return [scrambled, noise, soil]


def measure_confidence(folder: Path, perception, limit: int) -> None:
    from croprow_ros1.evaluation.ground_truth import central_row_from_label, load_label
    from croprow_ros1.evaluation.metric import row_errors
    from croprow_ros1.perception.imageio import find_by_stem, list_images, read_color

    rng = np.random.default_rng(0)
    right, wrong, neg = [], [], []
    files = list_images(folder / 'image')[:limit]
    for path in files:
        lab = find_by_stem(folder / 'label', path.stem)
        gt = central_row_from_label(load_label(lab))
        img = read_color(path)
        _, det = perception.detect_image(img)
        if det.valid and det.shifts != 3:
            dth, dp = row_errors(det, gt)
            ok = math.isfinite(dth) and abs(dth) <= 5.0 and abs(dp) <= 25.0
            (right if ok else wrong).append(det.confidence)
        for n in negatives(img, rng)[: 3 if len(neg) < 3 * 60 else 0]:
            _, d = perception.detect_image(n)
            neg.append(d.confidence if d.valid and d.shifts != 3 else -1.0)
    print(f'confidence: {len(files)} labelled images: {len(right)} right rows, {len(wrong)} '
          f'wrong rows, {len(neg)} negatives (scrambled tiles, noise, soil)')
    print('threshold | right rows kept | wrong rows kept | negatives kept')
    def kept(xs, c):
        return sum(x >= c for x in xs) / max(1, len(xs))

    for c in THRESHOLDS:
        print(f'{c:.2f} | {kept(right, c):.3f} | {kept(wrong, c):.3f} | {kept(neg, c):.3f}')
    for name, xs in (('right', right), ('wrong', wrong), ('negatives (valid)', [x for x in neg
                                                                              if x >= 0])):
        if xs:
            q = np.quantile(xs, [0.01, 0.05, 0.5])
            print(f'  {name}: confidence p1 {q[0]:.3f}, p5 {q[1]:.3f}, median {q[2]:.3f}')


def measure_confirm(folder: Path, perception, limit: int) -> None:
    from croprow_ros1.perception.imageio import list_images, read_color

    perception.reset()
    files = list_images(folder)[:limit]
    streaks, run = [], 0
    for path in files:
        _, det = perception.process(read_color(path))
        if det.eor_detected and det.shifts >= 1 and math.isfinite(det.eor_filtered):
            run += 1
        else:
            if run:
                streaks.append(run)
            run = 0
    if run:
        streaks.append(run)
    n = max(1, len(files))
    print(f'confirm: {len(files)} sequence frames (mid-row), in-band EOR streaks {sorted(streaks)}')
    print('exit_confirm_frames | false exits per 1000 frames')
    for k in range(1, 7):
        print(f'{k} | {1000.0 * sum(s >= k for s in streaks) / n:.2f}')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--labelled', type=Path, help='CRDLD-layout folder (image/, label/)')
    ap.add_argument('--sequence', type=Path, help='image folder of consecutive frames')
    ap.add_argument('--limit', type=int, default=100000)
    ap.add_argument('--threads', type=int, default=1)
    a = ap.parse_args(argv)
    from croprow_ros1.perception.pipeline import PerceptionConfig, RowPerception

    per = RowPerception(PerceptionConfig(detector='unet', threads=a.threads))
    t0 = time.perf_counter()
    if a.labelled:
        measure_confidence(a.labelled, per, a.limit)
    if a.sequence:
        measure_confirm(a.sequence, per, a.limit)
    print(f'({time.perf_counter() - t0:.0f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
