"""Reading images and masks from disk with clear errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff")


def list_images(folder: str | Path) -> list[Path]:
    """Image files of a folder, sorted by numeric stem where stems are numbers (CRDLD), else by name."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"image folder not found: {folder}")
    files = [p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()]
    return sorted(files, key=lambda p: (0, int(p.stem), "") if p.stem.isdigit() else (1, 0, p.stem))


def read_color(path: str | Path) -> np.ndarray:
    """Read a BGR uint8 image; raise ValueError when the file is missing or not an image."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"cannot read image {path} (missing, empty or not an image)")
    return img


def read_gray(path: str | Path) -> np.ndarray:
    """Read a single-channel uint8 image (masks, labels); raise ValueError when unreadable."""
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise ValueError(f"cannot read mask {path} (missing, empty or not an image)")
    return img


def find_by_stem(folder: str | Path, stem: str) -> Path | None:
    """The file in ``folder`` with this stem and any image suffix, or None."""
    for suffix in IMAGE_SUFFIXES:
        p = Path(folder) / f"{stem}{suffix}"
        if p.exists():
            return p
    return None

