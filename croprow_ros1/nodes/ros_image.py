"""sensor_msgs/Image <-> numpy without cv_bridge, and RowDetection -> croprow_ros1/CropRow.

This module imports ROS *message* classes only (never rospy), so it is usable and testable
without a ROS master. Debian's cv_bridge is built against numpy 1 and is not used.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from sensor_msgs.msg import CompressedImage, Image

from croprow_ros1.msg import CropRow
from croprow_ros1.perception.detection import RowDetection

# encoding -> (numpy dtype without byte order, channels)
_ENCODINGS = {
    'mono8': ('u1', 1),
    '8UC1': ('u1', 1),
    'bgr8': ('u1', 3),
    'rgb8': ('u1', 3),
    '8UC3': ('u1', 3),
    'bgra8': ('u1', 4),
    'rgba8': ('u1', 4),
    '8UC4': ('u1', 4),
    'mono16': ('u2', 1),
    '16UC1': ('u2', 1),
    '32FC1': ('f4', 1),
}

#: Encodings accepted by :func:`image_to_numpy`.
SUPPORTED_ENCODINGS = tuple(_ENCODINGS)


def _dtype(encoding: str, bigendian: bool) -> tuple[np.dtype, int]:
    try:
        kind, channels = _ENCODINGS[encoding]
    except KeyError:
        raise ValueError(
            f"unsupported image encoding {encoding!r}; supported: {', '.join(SUPPORTED_ENCODINGS)}"
        ) from None
    order = '>' if bigendian else '<'
    return np.dtype(order + kind if kind != 'u1' else kind), channels


def image_to_numpy(msg) -> np.ndarray:
    """Return a C-contiguous native-byte-order array (H, W) or (H, W, C) of a sensor_msgs/Image.

    Honours ``step`` (row padding) and ``is_bigendian``; the channel order is the message's
    (use :func:`to_bgr8` for a BGR image). Raises ``ValueError`` on an unsupported encoding,
    a zero size, a ``step`` smaller than a row, or a data buffer shorter than ``step * height``
    (the last row may come without its padding) or longer than it (a misdescribed frame).
    """
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    dtype, channels = _dtype(msg.encoding, bool(msg.is_bigendian))
    if height <= 0 or width <= 0:
        raise ValueError(f"empty image: {width}x{height}")
    row_bytes = width * channels * dtype.itemsize
    if step < row_bytes:
        raise ValueError(
            f"step {step} is smaller than one row of {width} px x {channels} ch x "
            f"{dtype.itemsize} B = {row_bytes} B ({msg.encoding})"
        )
    data = msg.data
    if isinstance(data, str):  # genpy may hand uint8[] back as str in old code paths
        data = data.encode('latin-1')
    elif isinstance(data, (list, tuple)):
        data = bytes(data)
    buf = np.frombuffer(data, dtype=np.uint8)
    needed = step * (height - 1) + row_bytes
    if buf.size < needed:
        raise ValueError(
            f"image data has {buf.size} B, expected at least {needed} B "
            f"({width}x{height}, step {step}, {msg.encoding})"
        )
    if buf.size > step * height:
        raise ValueError(
            f"image data has {buf.size} B, more than step x height = {step * height} B "
            f"({width}x{height}, step {step}, {msg.encoding}): the header misdescribes the frame"
        )
    if buf.size == step * height:
        rows = buf[: step * height].reshape(height, step)[:, :row_bytes]
    else:  # the last row comes without its padding
        rows = np.lib.stride_tricks.as_strided(buf, shape=(height, row_bytes), strides=(step, 1))
    arr = np.ascontiguousarray(rows).view(dtype)
    arr = arr.reshape(height, width, channels) if channels > 1 else arr.reshape(height, width)
    if not arr.dtype.isnative:
        arr = arr.astype(arr.dtype.newbyteorder('='))
    return arr


def to_bgr8(msg) -> np.ndarray:
    """Return a (H, W, 3) uint8 BGR array of a colour or mono image message."""
    arr = image_to_numpy(msg)
    enc = msg.encoding
    if enc in ('bgr8', '8UC3'):
        return arr
    if enc == 'rgb8':
        return np.ascontiguousarray(arr[:, :, ::-1])
    if enc in ('bgra8', '8UC4'):
        return np.ascontiguousarray(arr[:, :, :3])
    if enc == 'rgba8':
        return np.ascontiguousarray(arr[:, :, 2::-1])
    if enc in ('mono8', '8UC1'):
        return np.repeat(arr[:, :, None], 3, axis=2)
    if enc in ('mono16', '16UC1'):
        return np.repeat((arr >> 8).astype(np.uint8)[:, :, None], 3, axis=2)
    raise ValueError(f"cannot convert encoding {enc!r} to bgr8")


#: Full scale of each mask encoding: the encoding, never the values, decides the scale (a faint
#: mono8 prediction with a maximum of 1 is probability 1/255, not a 0/1 mask at full strength).
MASK_FULL_SCALE = {'mono8': 255.0, '8UC1': 255.0, 'mono16': 65535.0, '16UC1': 65535.0,
                   '32FC1': 1.0}


def to_mask(msg) -> np.ndarray:
    """Return the (H, W) float32 probability mask in [0, 1] of a single-channel mask image.

    The scale comes from the encoding (:data:`MASK_FULL_SCALE`): mono8 / 8UC1 = probability x 255
    (as segmentation_node publishes it), mono16 / 16UC1 x 65535, 32FC1 a probability (clipped to
    [0, 1], NaN -> 0).
    """
    if msg.encoding not in MASK_FULL_SCALE:
        raise ValueError(
            f"a crop-row mask must be single-channel (mono8, mono16 or 32FC1), got {msg.encoding!r}"
        )
    arr = image_to_numpy(msg).astype(np.float32)
    scale = MASK_FULL_SCALE[msg.encoding]
    if scale != 1.0:
        arr *= np.float32(1.0 / scale)
    return np.clip(np.nan_to_num(arr, nan=0.0), 0.0, 1.0)  # +-inf -> +-max -> 1 / 0


def numpy_to_image(arr: np.ndarray, encoding: str, header=None):
    """Return a sensor_msgs/Image holding ``arr`` (H, W) or (H, W, C) in ``encoding``.

    The array's shape and dtype must match the encoding (e.g. uint8 (H, W, 3) for bgr8).
    The data is written little-endian, with ``step = width * channels * itemsize``.
    """
    dtype, channels = _dtype(encoding, False)
    arr = np.asarray(arr)
    if arr.ndim == 3 and arr.shape[2] == 1 and channels == 1:
        arr = arr[:, :, 0]
    if arr.ndim not in (2, 3):
        raise ValueError(f"expected an (H, W) or (H, W, C) array, got shape {arr.shape}")
    got_channels = 1 if arr.ndim == 2 else arr.shape[2]
    if got_channels != channels:
        raise ValueError(f"{encoding} needs {channels} channel(s), array has {got_channels}")
    if arr.dtype.kind != dtype.kind or arr.dtype.itemsize != dtype.itemsize:
        raise ValueError(f"{encoding} needs dtype {dtype.name}, array has {arr.dtype.name}")
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"empty array of shape {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=dtype)
    msg = Image()
    if header is not None:
        msg.header = header
    msg.height, msg.width = int(arr.shape[0]), int(arr.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = int(arr.shape[1] * channels * dtype.itemsize)
    msg.data = arr.tobytes()
    return msg


def _f(value) -> float:
    value = float(value)
    return value if math.isfinite(value) else math.nan


def detection_to_msg(det, header=None):
    """Return a croprow_ros1/CropRow with the fields of a RowDetection (1:1, NaN when absent)."""

    msg = CropRow()
    if header is not None:
        msg.header = header
    msg.valid = bool(det.valid)
    msg.anchor_x = _f(det.anchor_x)
    msg.anchor_y = _f(det.anchor_y)
    msg.bottom_x = _f(det.bottom_x)
    msg.bottom_y = _f(det.bottom_y)
    msg.heading_error_rad = _f(det.heading_error_rad)
    msg.heading_error_deg = _f(det.heading_error_deg)
    msg.lateral_offset_px = _f(det.lateral_offset_px)
    msg.lateral_offset_norm = _f(det.lateral_offset_norm)
    msg.shifts = max(0, min(255, int(det.shifts)))
    msg.eor_detected = bool(det.eor_detected)
    msg.eor_raw = _f(det.eor_raw)
    msg.eor_filtered = _f(det.eor_filtered)
    msg.anchor_score = _f(det.anchor_score)
    msg.line_score = _f(det.line_score)
    msg.confidence = _f(det.confidence)
    msg.tracked = bool(det.tracked)
    msg.raw_valid = bool(det.raw_valid)
    msg.raw_anchor_x = _f(det.raw_anchor_x)
    msg.raw_bottom_x = _f(det.raw_bottom_x)
    msg.width = int(det.width)
    msg.height = int(det.height)
    return msg


def msg_to_detection(msg):
    """Inverse of :func:`detection_to_msg` (for tests and offline tools)."""
    return RowDetection(
        valid=bool(msg.valid), anchor_x=msg.anchor_x, anchor_y=msg.anchor_y,
        bottom_x=msg.bottom_x, bottom_y=msg.bottom_y, heading_error_rad=msg.heading_error_rad,
        lateral_offset_px=msg.lateral_offset_px, shifts=int(msg.shifts),
        eor_detected=bool(msg.eor_detected), eor_raw=msg.eor_raw, eor_filtered=msg.eor_filtered,
        anchor_score=msg.anchor_score, line_score=msg.line_score, confidence=msg.confidence,
        tracked=bool(msg.tracked), raw_valid=bool(msg.raw_valid), raw_anchor_x=msg.raw_anchor_x,
        raw_bottom_x=msg.raw_bottom_x, width=int(msg.width), height=int(msg.height),
    )


# ---- sensor_msgs/CompressedImage (JPEG / PNG, decoded with OpenCV) ---------------------------
# Debian 12 has no compressed image_transport plugin: the nodes decode `.../compressed` topics
# themselves. image_transport writes `format` as 'jpeg', 'png' or e.g. 'rgb8; jpeg compressed
# bgr8' (the pixels were compressed as bgr8, so imdecode's BGR output is right).

#: Upper bound of a decoded frame [pixels] (an 8K frame is 33 Mpx); larger is refused.
MAX_DECODED_PIXELS = 50_000_000


def is_compressed(msg) -> bool:
    """True for a sensor_msgs/CompressedImage (``format`` + ``data``, no ``encoding``)."""
    return hasattr(msg, 'format') and not hasattr(msg, 'encoding')


def compressed_to_bgr8(msg) -> np.ndarray:
    """Return the (H, W, 3) uint8 BGR array of a JPEG or PNG sensor_msgs/CompressedImage.

    Raises ``ValueError`` for empty data, a compressedDepth or other non-JPEG/PNG payload, data
    OpenCV cannot decode, or a frame larger than MAX_DECODED_PIXELS.
    """
    fmt = str(getattr(msg, 'format', '')).lower()
    if 'compresseddepth' in fmt:
        raise ValueError(f"CompressedImage format {msg.format!r} is a depth image, not a colour frame")
    data = msg.data
    if isinstance(data, str):
        data = data.encode('latin-1')
    elif isinstance(data, (list, tuple)):
        data = bytes(data)
    buf = np.frombuffer(data, dtype=np.uint8)
    if buf.size == 0:
        raise ValueError(f"empty CompressedImage (format {msg.format!r})")
    if buf[:3].tobytes() == b'\xff\xd8\xff':
        kind = 'jpeg'
    elif buf[:8].tobytes() == b'\x89PNG\r\n\x1a\n':
        kind = 'png'
    else:
        raise ValueError(f"CompressedImage data ({buf.size} B, format {msg.format!r}) is neither "
                         "JPEG nor PNG")
    img = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    if img is None or img.ndim != 3 or img.shape[0] == 0 or img.shape[1] == 0:
        raise ValueError(f"cannot decode the {kind} CompressedImage ({buf.size} B, format "
                         f"{msg.format!r}): truncated or corrupt")
    if img.shape[0] * img.shape[1] > MAX_DECODED_PIXELS:
        raise ValueError(f"decoded frame {img.shape[1]}x{img.shape[0]} exceeds "
                         f"{MAX_DECODED_PIXELS} px")
    return img


def any_to_bgr8(msg) -> np.ndarray:
    """BGR array of a sensor_msgs/Image (:func:`to_bgr8`) or CompressedImage
    (:func:`compressed_to_bgr8`)."""
    return compressed_to_bgr8(msg) if is_compressed(msg) else to_bgr8(msg)


def bgr8_to_compressed(bgr: np.ndarray, fmt: str = 'jpeg', header=None, quality: int = 90):
    """sensor_msgs/CompressedImage of a BGR array (``fmt`` 'jpeg' or 'png'; tests, bags)."""
    ext = {'jpeg': '.jpg', 'png': '.png'}.get(fmt)
    if ext is None:
        raise ValueError(f"format must be 'jpeg' or 'png', got {fmt!r}")
    params = [cv2.IMWRITE_JPEG_QUALITY, int(quality)] if fmt == 'jpeg' else []
    ok, enc = cv2.imencode(ext, np.ascontiguousarray(bgr), params)
    if not ok:
        raise ValueError(f"cannot encode a {bgr.shape} array as {fmt}")
    msg = CompressedImage()
    if header is not None:
        msg.header = header
    msg.format = fmt
    msg.data = enc.tobytes()
    return msg
