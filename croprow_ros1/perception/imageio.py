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


JPEG_SUFFIXES = (".jpg", ".jpeg")


def check_jpeg_complete(data: bytes, name: str | Path = "image") -> None:
    """Raise ValueError when JPEG bytes do not end with the end-of-image marker (FF D9).

    libjpeg decodes a truncated file with only a warning ("Premature end of JPEG file"), filling
    the missing part grey: such an image must be reported unreadable, not scored. In the entropy
    coded data 0xFF is always stuffed (FF 00), so FF D9 in the file's tail is the real marker;
    trailing padding (NUL bytes, as some cameras write) is allowed."""
    if not data.startswith(b"\xff\xd8"):
        raise ValueError(f"cannot read image {name}: not a JPEG file (no start-of-image marker)")
    tail = data.rstrip(b"\x00")[-2:]
    if tail != b"\xff\xd9":
        raise ValueError(f"cannot read image {name}: truncated JPEG (no end-of-image marker)")


def read_color(path: str | Path) -> np.ndarray:
    """Read a BGR uint8 image; raise ValueError when the file is missing, truncated or not an
    image."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"cannot read image {path} ({exc.strerror or exc})") from None
    if path.suffix.lower() in JPEG_SUFFIXES and data.startswith(b"\xff\xd8"):
        check_jpeg_complete(data, path)
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR) if data else None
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

