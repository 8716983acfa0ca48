"""CRDLD-layout training data: decoded once into memory, augmented per sample for field variations."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..evaluation.ground_truth import binarize_label
from ..perception.imageio import find_by_stem, list_images, read_color, read_gray
from .preprocess import resize_rgb


@dataclass
class CachedSet:
    """Images (N x S x S x 3 RGB uint8) and soft labels (N x S x S uint8, 255 = line) at input size."""

    images: np.ndarray
    labels: np.ndarray
    names: list[str]


def load_crdld(folders: list[str | Path], size: int, progress=None) -> CachedSet:
    """Decode every image/label pair of CRDLD-layout folders, resized to ``size``.

    Labels are binarised at 512 (nearest neighbour, > 127, as the dataset README says) and then
    area-resized, so thin lines keep their mass as soft values. A missing label is an error.
    """
    pairs = []
    for folder in folders:
        folder = Path(folder)
        for img_path in list_images(folder / "image"):
            lab = find_by_stem(folder / "label", img_path.stem)
            if lab is None:
                raise FileNotFoundError(f"no label for {img_path} in {folder / 'label'}")
            pairs.append((img_path, lab))
    if not pairs:
        raise FileNotFoundError(f"no images found in {[str(f) for f in folders]}")
    images = np.empty((len(pairs), size, size, 3), np.uint8)
    labels = np.empty((len(pairs), size, size), np.uint8)
    it = progress(pairs, desc="loading") if progress else pairs
    for i, (img_path, lab_path) in enumerate(it):
        images[i] = resize_rgb(read_color(img_path), size)
        lab512 = binarize_label(read_gray(lab_path)).astype(np.float32)
        labels[i] = np.rint(cv2.resize(lab512, (size, size), interpolation=cv2.INTER_AREA) * 255)
    return CachedSet(images, labels, [f"{p.parent.parent.name}/{p.stem}" for p, _ in pairs])


@dataclass(frozen=True)
class AugmentParams:
    """Augmentations that mimic CRDLD's field variations (probabilities per sample)."""

    hflip: float = 0.5
    affine: float = 0.7            # rotation / scale / shift
    max_rotation_deg: float = 12.0
    scale_range: tuple[float, float] = (0.85, 1.2)
    max_shift: float = 0.06        # fraction of the side
    colour: float = 0.9            # brightness / contrast / saturation / hue / gamma
    shadow: float = 0.35           # cast shadows: horizontal bands (a) and front blobs (b)
    blur: float = 0.2
    noise: float = 0.2
    line_width: float = 0.3        # widen or thin the label line


def _shadow(img: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    s = img.shape[0]
    mask = np.zeros((s, s), np.float32)
    if rng.random() < 0.5:  # horizontal band across the field (variation a)
        y0 = rng.uniform(0, s)
        h = rng.uniform(0.1, 0.5) * s
        tilt = rng.uniform(-0.3, 0.3) * s
        pts = np.array([[0, y0], [s, y0 + tilt], [s, y0 + tilt + h], [0, y0 + h]], np.int32)
    else:  # the robot's own shadow in front (variation b)
        cx, w = rng.uniform(0.2, 0.8) * s, rng.uniform(0.2, 0.6) * s
        top = rng.uniform(0.3, 0.8) * s
        pts = np.array([[cx - w / 3, top], [cx + w / 3, top], [cx + w, s], [cx - w, s]], np.int32)
    cv2.fillPoly(mask, [pts], 1.0)
    mask = cv2.GaussianBlur(mask, (0, 0), rng.uniform(2, 10))
    dark = rng.uniform(0.35, 0.7)
    return img * (1.0 - (1.0 - dark) * mask[..., None])


def augment(img: np.ndarray, lab: np.ndarray, rng: np.random.Generator,
            p: AugmentParams = AugmentParams()) -> tuple[np.ndarray, np.ndarray]:
    """Augment one RGB uint8 image and its uint8 soft label (same size); returns float32 copies."""
    s = img.shape[0]
    img = img.astype(np.float32)
    lab = lab.astype(np.float32) / 255.0
    if rng.random() < p.hflip:
        img, lab = img[:, ::-1], lab[:, ::-1]
    if rng.random() < p.affine:
        ang = rng.uniform(-p.max_rotation_deg, p.max_rotation_deg)
        sc = rng.uniform(*p.scale_range)
        m = cv2.getRotationMatrix2D((s / 2, s / 2), ang, sc)
        m[:, 2] += rng.uniform(-p.max_shift, p.max_shift, 2) * s
        img = cv2.warpAffine(np.ascontiguousarray(img), m, (s, s), flags=cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_REFLECT_101)
        lab = cv2.warpAffine(np.ascontiguousarray(lab), m, (s, s), flags=cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_REFLECT_101)
    if rng.random() < p.line_width:
        k = np.ones((3, 3), np.uint8)
        lab = cv2.dilate(lab, k) if rng.random() < 0.6 else cv2.erode(lab, k[:, :2])
    if rng.random() < p.colour:
        hsv = cv2.cvtColor(np.clip(img, 0, 255).astype(np.uint8), cv2.COLOR_RGB2HSV).astype(np.float32)
        hsv[..., 0] = (hsv[..., 0] + rng.uniform(-8, 8)) % 180
        hsv[..., 1] *= rng.uniform(0.6, 1.4)
        img = cv2.cvtColor(np.clip(hsv, 0, 255).astype(np.uint8), cv2.COLOR_HSV2RGB).astype(np.float32)
        mean = img.mean()
        img = (img - mean) * rng.uniform(0.65, 1.35) + mean * rng.uniform(0.6, 1.4)
        img = 255.0 * (np.clip(img, 0, 255) / 255.0) ** rng.uniform(0.7, 1.4)
    if rng.random() < p.shadow:
        img = _shadow(img, rng)
    if rng.random() < p.blur:
        if rng.random() < 0.5:
            img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.5, 1.8))
        else:
            n = int(rng.integers(3, 8))
            k = np.zeros((n, n), np.float32)
            k[n // 2] = 1.0 / n
            k = cv2.warpAffine(k, cv2.getRotationMatrix2D((n / 2 - 0.5, n / 2 - 0.5),
                                                          rng.uniform(0, 180), 1.0), (n, n))
            img = cv2.filter2D(img, -1, k / max(k.sum(), 1e-6))
    if rng.random() < p.noise:
        img = img + rng.normal(0, rng.uniform(3, 12), img.shape).astype(np.float32)
    return np.clip(img, 0, 255), np.clip(lab, 0, 1)


def target_at(lab: np.ndarray, out_size: int) -> np.ndarray:
    """Soft label at the network's output resolution (area resize keeps thin lines' mass)."""
    if lab.shape[0] == out_size:
        return lab
    return cv2.resize(lab, (out_size, out_size), interpolation=cv2.INTER_AREA)


def batches(n: int, batch_size: int, rng: np.random.Generator):
    """Shuffled index batches covering every sample once (the last batch may be smaller)."""
    order = rng.permutation(n)
    for i in range(0, n, batch_size):
        yield order[i:i + batch_size]

