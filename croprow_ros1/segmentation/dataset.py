"""CRDLD-layout training data: decoded once into memory, augmented per sample for field variations."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..evaluation.camera import camera_homography, max_tilt_up_deg, warp_camera
from ..evaluation.ground_truth import binarize_label
from ..perception.imageio import find_by_stem, list_images, read_color, read_gray
from .preprocess import resize_rgb


@dataclass
class CachedSet:
    """Images (N x S x S x 3 RGB uint8) and soft labels (N x S x S uint8, 255 = line) at input size."""

    images: np.ndarray
    labels: np.ndarray
    names: list[str]
    #: the same images and labels at ``hires_factor`` x S (``load_crdld(..., hires=True)``), for the
    #: camera-pose warp: a lower or steeper camera's view is a crop of the recording, and a crop of
    #: the S-px copy blown up is far blurrier than the camera would see (None: not kept)
    hi_images: np.ndarray | None = None
    hi_labels: np.ndarray | None = None


HIRES_FACTOR = 2


def load_crdld(folders: list[str | Path], size: int, progress=None, hires: bool = False) -> CachedSet:
    """Decode every image/label pair of CRDLD-layout folders, resized to ``size``.

    Labels are binarised at 512 (nearest neighbour, > 127, as the dataset README says) and then
    area-resized, so thin lines keep their mass as soft values. A missing label is an error.
    ``hires``: also keep them at ``HIRES_FACTOR`` x ``size`` (``CachedSet.hi_images``).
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
    big = HIRES_FACTOR * size
    hi_images = np.empty((len(pairs), big, big, 3), np.uint8) if hires else None
    hi_labels = np.empty((len(pairs), big, big), np.uint8) if hires else None
    it = progress(pairs, desc="loading") if progress else pairs
    for i, (img_path, lab_path) in enumerate(it):
        bgr = read_color(img_path)
        images[i] = resize_rgb(bgr, size)
        lab512 = binarize_label(read_gray(lab_path)).astype(np.float32)
        labels[i] = np.rint(cv2.resize(lab512, (size, size), interpolation=cv2.INTER_AREA) * 255)
        if hires:
            hi_images[i] = resize_rgb(bgr, big)
            interp = cv2.INTER_AREA if lab512.shape[0] > big else cv2.INTER_LINEAR
            hi_labels[i] = np.rint(cv2.resize(lab512, (big, big), interpolation=interp) * 255)
    return CachedSet(images, labels, [f"{p.parent.parent.name}/{p.stem}" for p, _ in pairs],
                     hi_images, hi_labels)


@dataclass(frozen=True)
class AugmentParams:
    """Augmentations for fields and cameras the training set never showed (probabilities per sample).

    Geometry: mirror, camera height / tilt (a ground-plane homography) and roll, scale and shift.
    Photometry, in linear light: exposure (down to low light with sensor noise), per-channel
    white balance gains, colour temperature, cast shadows; then a random camera gamma, contrast
    (flat light), saturation and hue; optics and transport: defocus or motion blur, a lower
    sensor resolution, JPEG compression.
    """

    hflip: float = 0.5
    camera: float = 0.5            # height / tilt / roll homography (croprow_ros1.evaluation.camera)
    height_range: tuple[float, float] = (0.7, 1.6)
    max_tilt_deg: float = 7.0
    max_roll_deg: float = 7.0
    min_camera_zoom: float = 0.0   # > 0: redraw a pose (up to 20 times, else no camera change) whose
                                   # view needs a zoom below this (camera_fit_zoom: the share of the
                                   # recorded image's side the new view uses; a low camera pitched
                                   # down sees ground the recording never held, and a tiny crop
                                   # blown up is no camera's image). 0: c7's draws, unchanged
    affine: float = 0.3            # rotation / scale / shift (borders reflect)
    max_rotation_deg: float = 12.0
    scale_range: tuple[float, float] = (0.85, 1.2)
    max_shift: float = 0.06        # fraction of the side
    line_width: float = 0.3        # widen or thin the label line
    row_end: float = 0.0           # the rows end in view: above a random image row (row_end_range
                                   # of the height) the crop is replaced by bare ground and the label
                                   # is cleared (a headland; CRDLD rarely shows one)
    row_end_range: tuple[float, float] = (0.15, 0.7)
    clean: float = 0.12            # this share of samples keeps its original colours
    exposure: float = 0.6          # exposure gain 2^U(-1.5, 1)
    low_light: float = 0.12        # exposure 2^U(-4, -2) with shot and read noise
    white_balance: float = 0.6     # per-channel gains
    max_wb_gain: float = 1.6       # R and B gains in [1/x, x] relative to G
    temperature: float = 0.4       # warm / cool cast along the blue-yellow axis
    shadow: float = 0.35           # cast shadows: horizontal bands (a) and front blobs (b)
    gamma: float = 0.5             # camera response gamma U(0.55, 1.8)
    contrast: float = 0.5          # blend with the mean (flat light) or stretch: U(0.35, 1.4)
    saturation: float = 0.5        # U(0, 1.7)
    hue_deg: float = 10.0          # hue rotation up to this many degrees (p = saturation)
    blur: float = 0.3              # defocus (sigma 0.5-3 px) or motion (3-13 px)
    resolution: float = 0.25       # down to 30-90 % of the side and back up
    jpeg: float = 0.3              # JPEG compression, quality uniform in jpeg_quality
    jpeg_quality: tuple[int, int] = (8, 90)
    jpeg_scale_max: float = 1.0    # > 1: compress at a random 1-x times the training size and scale
                                   # back (a camera's JPEG at its own resolution: smaller blocks)
    noise: float = 0.2             # extra Gaussian noise sigma 2-12
    sensor: float = 0.0            # another camera's transport chain (replaces resolution and jpeg
                                   # for the sample): the frame delivered at W x H, W = s x
                                   # log-U(sensor_side), H = W x log-U(sensor_aspect) (4:3, 16:9,
                                   # portrait ...), JPEG-compressed at that size with probability
                                   # sensor_jpeg (quality U(sensor_jpeg_quality); its 8x8 blocks and
                                   # 4:2:0 chroma at the sensor's pixels, which can be coarser than
                                   # the network's), then resized back as inference resizes
    sensor_side: tuple[float, float] = (0.45, 2.0)
    sensor_aspect: tuple[float, float] = (0.5, 1.3)
    sensor_jpeg: float = 0.8
    sensor_jpeg_quality: tuple[int, int] = (10, 90)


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
    dark = rng.uniform(0.25, 0.7)
    return img * (1.0 - (1.0 - dark) * mask[..., None])


def _ground(rgb: np.ndarray, ground: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Bare ground (S x S x 3 float): the mean and spread of the ``ground`` pixels' colour with a
    multi-scale noise texture (clods and stones at 2-32 px of a 512 image)."""
    s = rgb.shape[0]
    pix = rgb[ground > 0] if int(ground.sum()) >= 16 else rgb.reshape(-1, 3)
    mean, std = pix.mean(axis=0), np.clip(0.6 * pix.std(axis=0), 3.0, 25.0)
    tex = np.zeros((s, s), np.float32)
    for cell in (2, 4, 8, 16, 32):  # [px of a 512 image]; coarser cells weigh more
        n = max(2, round(512 / cell))
        tex += cv2.resize(rng.normal(0, 1, (n, n)).astype(np.float32), (s, s),
                          interpolation=cv2.INTER_CUBIC) * (cell / 32.0) ** 0.5 * rng.uniform(0.5, 1.0)
    tex = (tex - tex.mean()) / max(float(tex.std()), 1e-6)
    tint = rng.normal(0, 0.15, 3).astype(np.float32)  # channels not perfectly correlated
    return mean + std * (tex[..., None] * (1.0 + tint))


def _row_end(img: np.ndarray, lab: np.ndarray, rng: np.random.Generator,
             p: AugmentParams) -> tuple[np.ndarray, np.ndarray]:
    """The crop rows end at a random image row y_c (``row_end_range`` of the height): above it the
    field is bare ground (``_ground``, from the colours of this image's pixels that are neither
    labelled row nor green), and the label above y_c is cleared. RGB float 0-255 and a float
    label in [0, 1], same size; returns new arrays."""
    s = img.shape[0]
    y_c = round(rng.uniform(*p.row_end_range) * s)
    if y_c <= 0:
        return img, lab
    rgb = img.astype(np.float32)
    r = max(1, round(s / 64))
    crop = cv2.dilate((lab > 0.05).astype(np.uint8), np.ones((2 * r + 1, 2 * r + 1), np.uint8))
    green = (2.0 * rgb[..., 1] - rgb[..., 0] - rgb[..., 2]) > 20.0
    ground = ((crop == 0) & ~green).astype(np.uint8)
    bare = _ground(rgb, ground, rng)
    w = np.zeros((s, 1, 1), np.float32)  # 1 above y_c, a short ramp to 0 below it (no seam)
    w[:y_c] = 1.0
    band = max(1, round(s / 128))
    w[y_c:y_c + band, 0, 0] = np.linspace(1.0, 0.0, band + 2)[1:-1][: max(0, min(band, s - y_c))]
    out = rgb * (1.0 - w) + bare * w
    lab = lab.copy()
    lab[:y_c] = 0.0
    return np.clip(out, 0, 255), lab


def _motion_kernel(n: int, angle_deg: float) -> np.ndarray:
    k = np.zeros((n, n), np.float32)
    k[n // 2] = 1.0 / n
    k = cv2.warpAffine(k, cv2.getRotationMatrix2D((n / 2 - 0.5, n / 2 - 0.5), angle_deg, 1.0), (n, n))
    return k / max(float(k.sum()), 1e-6)


def camera_fit_zoom(size: int, height: float, tilt: float, roll: float) -> float:
    """The zoom ``camera_homography`` fits for this pose: the share (0-1] of the recorded image's
    side that the moved camera's view uses (1: no zoom; 0.5: half the side, blown up 2x)."""
    fit = camera_homography(size, height, tilt, roll)
    raw = camera_homography(size, height, tilt, roll, fit=False)
    return float(np.linalg.norm(fit[:, 0]) / np.linalg.norm(raw[:, 0]))


def _camera_pose(s: int, rng, p: AugmentParams):
    """A random camera-pose homography, or None (no usable pose in 20 draws with min_camera_zoom)."""
    lo, hi = p.height_range
    for _ in range(20 if p.min_camera_zoom > 0 else 1):
        height = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
        tilt = rng.uniform(-min(p.max_tilt_deg, max_tilt_up_deg()), p.max_tilt_deg)
        roll = rng.uniform(-p.max_roll_deg, p.max_roll_deg)
        if p.min_camera_zoom <= 0 or camera_fit_zoom(s, height, tilt, roll) >= p.min_camera_zoom:
            return camera_homography(s, height, tilt, roll)
    return None


def _geometry(img, lab, rng, p: AugmentParams, hires=None):
    s = img.shape[0]
    flip = rng.random() < p.hflip
    if flip:
        img, lab = img[:, ::-1], lab[:, ::-1]
    if rng.random() < p.camera:
        m = _camera_pose(s, rng, p)
        if m is not None and hires is not None:
            # warp the large copy, then resize as the camera's frame is resized: the view stays
            # as sharp as the recording allows (a crop of the S-px copy blown up is not)
            big_img = np.asarray(hires[0], np.float32)
            big_lab = np.asarray(hires[1], np.float32) / 255.0  # uint8 soft label, as ``lab``'s
            if flip:
                big_img, big_lab = big_img[:, ::-1], big_lab[:, ::-1]
            k = big_img.shape[0] / s
            zoom = np.diag([k, k, 1.0])
            mb = zoom @ m @ np.linalg.inv(zoom)
            img = cv2.resize(warp_camera(big_img, mb), (s, s), interpolation=cv2.INTER_AREA)
            lab = cv2.resize(warp_camera(big_lab, mb), (s, s), interpolation=cv2.INTER_AREA)
        elif m is not None:
            img, lab = warp_camera(img, m), warp_camera(lab, m)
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
    return np.ascontiguousarray(img), np.ascontiguousarray(lab)


def _photometry(img: np.ndarray, rng: np.random.Generator, p: AugmentParams) -> np.ndarray:
    """RGB float 0-255 -> RGB float 0-255 under another light, camera and white balance."""
    lin = (np.clip(img, 0, 255) / 255.0) ** 2.2            # approximately linear light
    if rng.random() < p.white_balance:
        g = np.exp(rng.uniform(-np.log(p.max_wb_gain), np.log(p.max_wb_gain), 3)).astype(np.float32)
        lin = lin * (g / g[1])
    if rng.random() < p.temperature:                        # warm (+) or cool (-) along blue-yellow
        t = rng.uniform(-0.45, 0.45)
        lin = lin * np.array([1 + t, 1 + 0.25 * t, 1 - t], np.float32).clip(0.2)
    if rng.random() < p.shadow:
        lin = _shadow(lin, rng)
    low = rng.random() < p.low_light
    if low:
        gain = 2.0 ** rng.uniform(-4, -2)
    elif rng.random() < p.exposure:
        gain = 2.0 ** rng.uniform(-1.5, 1.0)
    else:
        gain = 1.0
    lin = lin * gain
    if low:  # shot noise (Poisson-like, full well ~ 1000 e-) and read noise on the dark frame
        electrons = rng.uniform(300, 2000)
        lin = lin + rng.normal(0, 1, lin.shape).astype(np.float32) * np.sqrt(np.maximum(lin, 0) / electrons)
        lin = lin + rng.normal(0, rng.uniform(0.002, 0.01), lin.shape).astype(np.float32)
    gamma = rng.uniform(0.55, 1.8) if rng.random() < p.gamma else 1.0
    out = np.clip(lin, 0, 1) ** (1 / 2.2 * gamma) * 255.0
    if rng.random() < p.contrast:
        out = (out - out.mean()) * rng.uniform(0.35, 1.4) + out.mean()
    if rng.random() < p.saturation:
        grey = out.mean(axis=2, keepdims=True)
        out = grey + (out - grey) * rng.uniform(0.0, 1.7)
        if p.hue_deg > 0:
            hsv = cv2.cvtColor(np.clip(out, 0, 255).astype(np.uint8), cv2.COLOR_RGB2HSV).astype(np.float32)
            hsv[..., 0] = (hsv[..., 0] + rng.uniform(-p.hue_deg, p.hue_deg) / 2) % 180
            out = cv2.cvtColor(hsv.astype(np.uint8), cv2.COLOR_HSV2RGB).astype(np.float32)
    return np.clip(out, 0, 255).astype(np.float32)


def _sensor(img: np.ndarray, rng: np.random.Generator, p: AugmentParams) -> np.ndarray:
    """Another camera's transport: the S x S float RGB frame delivered at W x H (area resize down,
    linear up), JPEG-compressed there with probability ``sensor_jpeg``, and resized back to S x S
    as the preprocessing resizes any camera's frame. Returns a new float32 array."""
    s = img.shape[0]
    w = max(16, round(s * float(np.exp(rng.uniform(*np.log(p.sensor_side))))))
    h = max(16, round(w * float(np.exp(rng.uniform(*np.log(p.sensor_aspect))))))
    out = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA if w * h < s * s else cv2.INTER_LINEAR)
    if rng.random() < p.sensor_jpeg:
        q = int(rng.integers(p.sensor_jpeg_quality[0], p.sensor_jpeg_quality[1] + 1))
        ok, buf = cv2.imencode(".jpg", np.clip(out, 0, 255).astype(np.uint8), [cv2.IMWRITE_JPEG_QUALITY, q])
        if ok:
            out = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    back = cv2.INTER_AREA if w * h > s * s else cv2.INTER_LINEAR
    return cv2.resize(out.astype(np.float32), (s, s), interpolation=back)


def _optics(img: np.ndarray, rng: np.random.Generator, p: AugmentParams) -> np.ndarray:
    s = img.shape[0]
    if rng.random() < p.blur:
        if rng.random() < 0.5:
            img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.5, 3.0))
        else:
            img = cv2.filter2D(img, -1, _motion_kernel(int(rng.integers(3, 14)), rng.uniform(0, 180)))
    if p.sensor > 0 and rng.random() < p.sensor:  # (no draw when off: the default's draws are unchanged)
        if rng.random() < p.noise:
            img = img + rng.normal(0, rng.uniform(2, 12), img.shape).astype(np.float32)
        return _sensor(img, rng, p)
    if rng.random() < p.resolution:
        small = max(16, round(s * rng.uniform(0.3, 0.9)))
        img = cv2.resize(cv2.resize(img, (small, small), interpolation=cv2.INTER_AREA), (s, s),
                         interpolation=cv2.INTER_LINEAR)
    if rng.random() < p.noise:
        img = img + rng.normal(0, rng.uniform(2, 12), img.shape).astype(np.float32)
    if rng.random() < p.jpeg:
        q = int(rng.integers(p.jpeg_quality[0], p.jpeg_quality[1] + 1))
        big = s
        if p.jpeg_scale_max > 1.0:
            big = round(s * rng.uniform(1.0, p.jpeg_scale_max))
        src = img if big == s else cv2.resize(img, (big, big), interpolation=cv2.INTER_LINEAR)
        ok, buf = cv2.imencode(".jpg", np.clip(src, 0, 255).astype(np.uint8), [cv2.IMWRITE_JPEG_QUALITY, q])
        if ok:
            dec = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED).astype(np.float32)
            img = dec if big == s else cv2.resize(dec, (s, s), interpolation=cv2.INTER_AREA)
    return img


def augment(img: np.ndarray, lab: np.ndarray, rng: np.random.Generator,
            p: AugmentParams = AugmentParams(), hires=None) -> tuple[np.ndarray, np.ndarray]:
    """Augment one RGB uint8 image and its uint8 soft label (same size); returns float32 copies.

    ``hires``: (image, label) of the same frame at a larger size (``load_crdld(hires=True)``): the
    camera-pose warp then samples it (and resizes to the image's size). Same random draws either way."""
    img = img.astype(np.float32)
    lab = lab.astype(np.float32) / 255.0
    img, lab = _geometry(img, lab, rng, p, hires)
    if p.row_end > 0 and rng.random() < p.row_end:
        img, lab = _row_end(img, lab, rng, p)
    if rng.random() >= p.clean:
        img = _photometry(img, rng, p)
    img = _optics(img, rng, p)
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

