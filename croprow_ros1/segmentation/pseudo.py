"""Pseudo-labels for self-training on unlabelled field images (e.g. CRDLD v2 with maize).

The current model segments each image and its mirror (test-time augmentation); the averaged
mask is turned into clean straight row lines like the hand labels. An image is kept only when
the result is trustworthy: enough lines, most mask pixels explained by them, a confident
triangle scan, and the scan of the mirrored prediction agreeing with the original.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from .. import SCAN_SIZE
from ..evaluation.ground_truth import extract_lines
from ..perception.imageio import list_images, read_color
from ..perception.scan import ScanParams, triangle_scan
from .infer import load_segmenter

#: Pseudo-labels judge the whole mask, not a row to steer by: a central row that starts below
#: every anchor band (the scan's fallback row, shifts = 3) is kept as the paper's scan keeps it,
#: and min_confidence judges the line contrast alone (as when these thresholds were set).
_SCAN = ScanParams(fallback_valid=True, full_support=0.0)


@dataclass(frozen=True)
class PseudoLabelParams:
    threshold: float = 0.5          # probability -> line pixel
    line_width: int = 8             # drawn label width at 512 [px] (CRDLD v1 style)
    min_lines: int = 2
    min_line_length: float = 60.0   # shorter fragments are ignored [px at 512]
    duplicate_px: float = 14.0      # lines this close at both ends are one row [px]
    min_explained: float = 0.8      # share of mask pixels within the drawn lines
    min_confidence: float = 0.5     # triangle-scan confidence on the averaged mask
    max_flip_theta_deg: float = 2.5  # scan of the mirrored prediction vs the original
    max_flip_offset_px: float = 10.0


def pseudo_label(prob: np.ndarray, prob_flipped_back: np.ndarray, p: PseudoLabelParams):
    """(label 512x512 uint8 or None, reason) from a prediction and its un-mirrored flip twin."""
    det_a, det_b = triangle_scan(prob, _SCAN), triangle_scan(prob_flipped_back, _SCAN)
    if not (det_a.valid and det_b.valid):
        return None, "no row"
    if (abs(det_a.heading_error_deg - det_b.heading_error_deg) > p.max_flip_theta_deg
            or abs(det_a.bottom_x - det_b.bottom_x) > p.max_flip_offset_px):
        return None, "flip disagreement"
    mean = 0.5 * (prob + prob_flipped_back)
    det = triangle_scan(mean, _SCAN)
    if not det.valid or det.confidence < p.min_confidence:
        return None, "low confidence"
    binary = (mean >= p.threshold).astype(np.uint8)
    lines = [ln for ln in extract_lines(binary) if ln.length >= p.min_line_length and ln.dy > 0.3]
    if len(lines) < p.min_lines:
        return None, "too few lines"
    fragments = np.zeros((SCAN_SIZE, SCAN_SIZE), np.uint8)
    for ln in lines:
        cv2.line(fragments, (round(ln.x0), round(ln.y0)), (round(ln.x1), round(ln.y1)), 1, p.line_width)
    explained = float((binary & fragments).sum()) / max(int(binary.sum()), 1)
    if explained < p.min_explained:
        return None, "mask not explained by straight lines"
    # Hand labels run each row from where the rows start (far end) to the image border: extend
    # the fragments the network found the same way.
    y_top = min(ln.y0 for ln in lines)
    rows: list = []  # one line per row: a thick predicted row can yield parallel duplicates
    for ln in sorted(lines, key=lambda q: -q.length):
        if all(abs(ln.x_at(y_top) - r.x_at(y_top)) > p.duplicate_px
               or abs(ln.bottom_x - r.bottom_x) > p.duplicate_px for r in rows):
            rows.append(ln)
    label = np.zeros((SCAN_SIZE, SCAN_SIZE), np.uint8)
    for ln in rows:
        cv2.line(label, (round(ln.x_at(y_top)), round(y_top)), (round(ln.x_at(SCAN_SIZE - 1)), SCAN_SIZE - 1),
                 255, p.line_width)
    return label, "ok"


def make_pseudo_labels(images: str | Path, model: str | Path | None, out: str | Path,
                       params: PseudoLabelParams | None = None, threads: int = 2,
                       oversample_min_stem: int | None = None, oversample: int = 1) -> dict:
    """Write a CRDLD-layout folder (image/, label/) of the trusted pseudo-labelled images.

    Kept images whose numeric stem is >= ``oversample_min_stem`` are written ``oversample`` times
    (stems ``N``, ``N_m1``, ...): CRDLD v2's few maize frames (stems 1075+) weigh more that way.
    """
    p = params or PseudoLabelParams()
    seg = load_segmenter(model, "onnx", threads)
    out = Path(out)
    (out / "image").mkdir(parents=True, exist_ok=True)
    (out / "label").mkdir(parents=True, exist_ok=True)
    reasons: dict[str, int] = {}
    for path in tqdm(list_images(images), desc="pseudo-labels"):
        bgr = read_color(path)
        prob = seg(bgr)
        prob_flip = seg(np.ascontiguousarray(bgr[:, ::-1]))[:, ::-1]
        label, why = pseudo_label(prob, np.ascontiguousarray(prob_flip), p)
        reasons[why] = reasons.get(why, 0) + 1
        if label is not None:
            heavy = (oversample_min_stem is not None and path.stem.isdigit()
                     and int(path.stem) >= oversample_min_stem)
            copies = max(1, oversample) if heavy else 1
            for r in range(copies):
                stem = path.stem if r == 0 else f"{path.stem}_m{r}"
                shutil.copyfile(path, out / "image" / f"{stem}{path.suffix}")
                cv2.imwrite(str(out / "label" / f"{stem}.png"), label)
    return reasons
