"""Pre- and post-processing shared by training and every inference backend (numpy + OpenCV)."""

from __future__ import annotations

import cv2
import numpy as np

from .. import SCAN_SIZE

#: Input normalisation: x = (rgb / 255 - MEAN) / STD.
MEAN = 0.5
STD = 0.25
MIN_IMAGE_SIDE = 32

#: Input normalisations (``UNetConfig.norm``, stored in model.pt and the ONNX metadata):
#: ``fixed``: x = (rgb / 255 - MEAN) / STD (the first shipped model);
#: ``image``: each image's colour channels are standardised to CRDLD's mean and spread first
#: (per image, per channel), so a white balance, exposure or contrast the training set never
#: showed reaches the network as the colours it was trained on.
NORMS = ("fixed", "image")
#: Means and standard deviations of the R, G, B channels of one CRDLD v1 train image (averaged
#: over the 750 images, 0-255 at the 256x256 network input): the target of the ``image`` norm.
CRDLD_MEAN = (111.5, 113.7, 113.9)
CRDLD_STD = (40.0, 37.4, 36.7)
#: The smallest channel spread the ``image`` norm divides by (0-255 units): a flat image (one
#: colour, a lens cap) is not stretched into amplified noise.
MIN_CHANNEL_STD = 6.0


def check_image(bgr: np.ndarray) -> np.ndarray:
    """Validate a camera image (HxWx3 uint8, BGR) and return it; raise ValueError naming the problem."""
    img = np.asarray(bgr)
    if img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 1):
        raise ValueError(f"expected a 3-channel colour image, got a grayscale image of shape {img.shape}")
    if img.ndim != 3:
        raise ValueError(f"expected an HxWx3 colour image, got shape {img.shape}")
    if img.shape[2] == 4:
        raise ValueError(f"expected a 3-channel colour image, got 4 channels (RGBA/BGRA) {img.shape}: "
                         "drop the alpha channel first")
    if img.shape[2] != 3:
        raise ValueError(f"expected 3 colour channels, got {img.shape[2]}")
    if min(img.shape[:2]) < MIN_IMAGE_SIDE:
        raise ValueError(f"image {img.shape[1]}x{img.shape[0]} is too small (min side {MIN_IMAGE_SIDE} px)")
    if img.dtype != np.uint8:
        raise ValueError(f"expected a uint8 image, got dtype {img.dtype}")
    return img


def resize_rgb(bgr: np.ndarray, size: int) -> np.ndarray:
    """BGR camera image -> size x size RGB uint8 (area interpolation when shrinking)."""
    img = check_image(bgr)
    interp = cv2.INTER_AREA if min(img.shape[:2]) > size else cv2.INTER_LINEAR
    return cv2.cvtColor(cv2.resize(img, (size, size), interpolation=interp), cv2.COLOR_BGR2RGB)


def _channel_affine(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per image: gain and bias (N x 3) with standardize(v) = v * gain + bias."""
    imgs = rgb[None] if rgb.ndim == 3 else rgb
    gains = np.empty((len(imgs), 3), np.float32)
    biases = np.empty((len(imgs), 3), np.float32)
    for i, img in enumerate(imgs):
        mean, std = cv2.meanStdDev(np.ascontiguousarray(img))  # fast per-channel statistics
        mean, std = mean.ravel().astype(np.float32), std.ravel().astype(np.float32)
        gains[i] = np.asarray(CRDLD_STD, np.float32) / np.maximum(std, np.float32(MIN_CHANNEL_STD))
        biases[i] = np.asarray(CRDLD_MEAN, np.float32) - mean * gains[i]
    return gains, biases


def standardize_channels(rgb: np.ndarray) -> np.ndarray:
    """Per image and channel: (v - mean) / max(std, MIN_CHANNEL_STD) * CRDLD_STD + CRDLD_MEAN.

    ``rgb``: H x W x 3 or N x H x W x 3 (uint8 or float, 0-255); returns float32, same shape.
    """
    x = np.asarray(rgb)
    gains, biases = _channel_affine(x)
    out = (x[None] if x.ndim == 3 else x).astype(np.float32) * gains[:, None, None] + biases[:, None, None]
    return out[0] if x.ndim == 3 else out


def to_tensor(rgb: np.ndarray, norm: str = "fixed") -> np.ndarray:
    """size x size x 3 RGB (0-255; or a batch N x size x size x 3) -> float32 N x 3 x size x size."""
    x = np.asarray(rgb)
    if x.ndim == 3:
        x = x[None]
    scale = np.float32(1.0 / (255.0 * STD))
    if norm == "fixed":
        y = x.astype(np.float32) * scale - np.float32(MEAN / STD)
    elif norm == "image":  # the standardisation and the fixed scaling as one affine map
        gains, biases = _channel_affine(x)
        gains, biases = gains * scale, biases * scale - np.float32(MEAN / STD)
        out = np.empty((x.shape[0], 3, x.shape[1], x.shape[2]), np.float32)
        for i, img in enumerate(x):  # per channel plane: contiguous, fast
            for c, plane in enumerate(cv2.split(np.ascontiguousarray(img))):
                np.multiply(plane, gains[i, c], out=out[i, c], dtype=np.float32)
                out[i, c] += biases[i, c]
        return out
    else:
        raise ValueError(f"norm must be one of {NORMS}, got {norm!r}")
    return np.ascontiguousarray(y.transpose(0, 3, 1, 2))


def preprocess(bgr: np.ndarray, input_size: int, norm: str = "fixed") -> np.ndarray:
    """One BGR image -> the network input, 1 x 3 x input_size x input_size float32."""
    return to_tensor(resize_rgb(bgr, input_size), norm)


def postprocess(prob: np.ndarray) -> np.ndarray:
    """Network probabilities (any square size, leading singleton axes allowed) -> 512x512 float32."""
    p = np.asarray(prob, dtype=np.float32)
    p = p.reshape(p.shape[-2:])
    if p.shape != (SCAN_SIZE, SCAN_SIZE):
        p = cv2.resize(p, (SCAN_SIZE, SCAN_SIZE), interpolation=cv2.INTER_LINEAR)
    return p
