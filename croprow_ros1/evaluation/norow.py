"""Images that hold no crop row to follow, and how often a detector reports one on them anyway.

``make_no_row_set(out, field_images)`` writes a folder of such images (512 x 512 JPEG):

- ``noise_*``: Gaussian RGB noise of random mean and spread
- ``solid_*``: one colour, faint sensor noise, JPEG
- ``clouds_*``: smooth coloured noise (several octaves), like an out-of-focus scene
- ``bricks_*``: a brick wall (running bond, random brick colours, mortar, a random tilt)
- ``gravel_*``: random grey-brown stones (ellipses) on soil
- ``strokes_*``: short random strokes in greens and browns (litter, weeds without rows)
- ``rot90_*``: field frames turned by 90 degrees (the rows run across the view)
- ``blur_*``: field frames blurred beyond recognition (Gaussian sigma 6 % of the width)

``score_no_row(detect_fn, folder, thresholds)`` counts the images with a valid row and those
whose confidence also reaches each threshold (what the state machine would follow).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from ..perception.imageio import list_images, read_color

SIZE = 512
SYNTHETIC_KINDS = ("noise", "solid", "clouds", "bricks", "gravel", "strokes")
FIELD_KINDS = ("rot90", "blur")


def _jpeg(img: np.ndarray, q: int) -> np.ndarray:
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, q])
    return cv2.imdecode(buf, cv2.IMREAD_COLOR) if ok else img


def _noise(rng):
    mean = rng.uniform(40, 200, 3)
    sd = rng.uniform(10, 70)
    return np.clip(rng.normal(mean, sd, (SIZE, SIZE, 3)), 0, 255).astype(np.uint8)


def _solid(rng):
    img = np.empty((SIZE, SIZE, 3), np.float32)
    img[:] = rng.uniform(0, 255, 3)
    img += rng.normal(0, rng.uniform(0.5, 3), img.shape)
    return _jpeg(np.clip(img, 0, 255).astype(np.uint8), int(rng.integers(60, 95)))


def _clouds(rng):
    img = np.zeros((SIZE, SIZE, 3), np.float32)
    for octave in range(1, 6):
        n = 2 ** (octave + 1)
        layer = cv2.resize(rng.normal(0, 1, (n, n, 3)).astype(np.float32), (SIZE, SIZE),
                           interpolation=cv2.INTER_CUBIC)
        img += layer / octave
    img = (img - img.mean()) / (img.std() + 1e-6)
    base = rng.uniform(60, 190, 3)
    return np.clip(base + img * rng.uniform(15, 50), 0, 255).astype(np.uint8)


def _bricks(rng):
    bh = int(rng.integers(20, 60))
    bw = int(bh * rng.uniform(1.8, 3.2))
    big = 2 * SIZE
    mortar = rng.uniform(150, 220, 3)
    img = np.empty((big, big, 3), np.float32)
    img[:] = mortar
    base = rng.uniform([40, 50, 110], [90, 110, 200])  # BGR reds and browns
    gap = max(2, bh // 8)
    for r, y in enumerate(range(0, big, bh)):
        off = (bw // 2) * (r % 2)
        for x in range(-off, big, bw):
            col = np.clip(base + rng.normal(0, 15, 3), 0, 255)
            cv2.rectangle(img, (x + gap, y + gap), (x + bw - gap, y + bh - gap), col.tolist(), -1)
    img += rng.normal(0, 8, img.shape)
    m = cv2.getRotationMatrix2D((big / 2, big / 2), rng.uniform(-30, 30), 1.0)
    img = cv2.warpAffine(img, m, (big, big))[SIZE // 2:SIZE // 2 + SIZE, SIZE // 2:SIZE // 2 + SIZE]
    return _jpeg(np.clip(img, 0, 255).astype(np.uint8), 85)


def _gravel(rng):
    img = np.empty((SIZE, SIZE, 3), np.float32)
    img[:] = rng.uniform([40, 60, 70], [90, 110, 130])
    for _ in range(int(rng.integers(300, 900))):
        c = (int(rng.integers(0, SIZE)), int(rng.integers(0, SIZE)))
        ax = (int(rng.integers(3, 16)), int(rng.integers(3, 16)))
        grey = rng.uniform(80, 230)
        col = np.clip(grey + rng.normal(0, 12, 3), 0, 255).tolist()
        cv2.ellipse(img, c, ax, rng.uniform(0, 180), 0, 360, col, -1)
    img += rng.normal(0, 6, img.shape)
    return _jpeg(np.clip(cv2.GaussianBlur(img, (0, 0), 0.8), 0, 255).astype(np.uint8), 85)


def _strokes(rng):
    img = np.empty((SIZE, SIZE, 3), np.float32)
    img[:] = rng.uniform([40, 60, 80], [80, 100, 130])
    for _ in range(int(rng.integers(150, 500))):
        x, y = rng.uniform(0, SIZE, 2)
        a = rng.uniform(0, math.pi)
        ln = rng.uniform(5, 40)
        green = rng.random() < 0.6
        col = (rng.uniform(20, 70), rng.uniform(110, 200), rng.uniform(40, 110)) if green else \
            (rng.uniform(30, 60), rng.uniform(60, 100), rng.uniform(90, 140))
        p2 = (int(x + ln * math.cos(a)), int(y + ln * math.sin(a)))
        cv2.line(img, (int(x), int(y)), p2, col, int(rng.integers(1, 5)))
    return _jpeg(np.clip(img + rng.normal(0, 5, img.shape), 0, 255).astype(np.uint8), 85)


_MAKERS = {"noise": _noise, "solid": _solid, "clouds": _clouds, "bricks": _bricks, "gravel": _gravel,
           "strokes": _strokes}


def make_no_row_set(out: str | Path, field_images: str | Path | None = None, n_per_kind: int = 8,
                    seed: int = 0) -> list[Path]:
    """Write the no-row images to ``out``; field kinds need ``field_images`` (a folder of field
    frames, e.g. CRDLD v1 val/image, taken evenly spread). Returns the written paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    written = []
    for kind in SYNTHETIC_KINDS:
        for i in range(n_per_kind):
            path = out / f"{kind}_{i:02d}.jpg"
            cv2.imwrite(str(path), _MAKERS[kind](rng), [cv2.IMWRITE_JPEG_QUALITY, 95])
            written.append(path)
    if field_images is not None:
        frames = list_images(field_images)
        if not frames:
            raise FileNotFoundError(f"no images in {field_images}")
        pick = [frames[int(i)] for i in np.linspace(0, len(frames) - 1, n_per_kind).round()]
        for i, src in enumerate(pick):
            bgr = cv2.resize(read_color(src), (SIZE, SIZE), interpolation=cv2.INTER_AREA)
            turned = cv2.rotate(bgr, cv2.ROTATE_90_CLOCKWISE if i % 2 else cv2.ROTATE_90_COUNTERCLOCKWISE)
            for kind, img in (("rot90", turned), ("blur", cv2.GaussianBlur(bgr, (0, 0), 0.06 * SIZE))):
                path = out / f"{kind}_{i:02d}.jpg"
                cv2.imwrite(str(path), img, [cv2.IMWRITE_JPEG_QUALITY, 95])
                written.append(path)
    return written


def score_no_row(detect_fn: Callable[[np.ndarray], object], folder: str | Path,
                 thresholds: tuple[float, ...] = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)) -> dict:
    """Run ``detect_fn`` (BGR -> RowDetection) on every image of ``folder``: per image validity
    and confidence, and per threshold the share of images with a valid row at or above it."""
    rows = []
    for path in list_images(folder):
        det = detect_fn(read_color(path))
        kind = path.stem.rsplit("_", 1)[0]
        rows.append({"image": path.name, "kind": kind, "valid": int(det.valid),
                     "confidence": float(det.confidence), "shifts": int(det.shifts)})
    n = len(rows)
    if not n:
        raise FileNotFoundError(f"no images in {folder}")
    share = {f"{t:g}": sum(r["valid"] and r["confidence"] >= t for r in rows) / n for t in thresholds}
    kinds = sorted({r["kind"] for r in rows})
    per_kind = {k: {"n": sum(r["kind"] == k for r in rows),
                    "valid": sum(r["valid"] for r in rows if r["kind"] == k)} for k in kinds}
    return {"n": n, "valid": sum(r["valid"] for r in rows), "share_valid_at_or_above": share,
            "per_kind": per_kind, "images": rows}
