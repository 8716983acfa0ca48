"""nodes/ros_image.py's rules that a user meets: every CropRow field set away from its default
survives the round trip, the error texts name what is wrong, a big-endian frame comes back in
native byte order, CompressedImage data in every form genpy hands over, the kind of a corrupt
payload, the decoded-size bound, and the encoder's format, quality and header."""

from __future__ import annotations

import dataclasses
import types

import numpy as np
import pytest

pytest.importorskip('sensor_msgs.msg')  # a failure under CROPROW_REQUIRE_ROS (conftest.py)

from sensor_msgs.msg import CompressedImage, Image
from std_msgs.msg import Header

from croprow_ros1.nodes import ros_image as R
from croprow_ros1.perception.detection import RowDetection


def _frame(h=48, w=64):
    rng = np.random.default_rng(3)
    return rng.integers(0, 256, (h, w, 3), dtype=np.uint8)


def test_every_detection_field_away_from_its_default_survives_the_message():
    defaults = RowDetection()
    det = RowDetection(valid=True, anchor_x=201.5, anchor_y=37.5, bottom_x=300.25,
                       bottom_y=470.0, heading_error_rad=-0.25, lateral_offset_px=-33.5,
                       shifts=2, eor_detected=True, eor_raw=180.0, eor_filtered=175.5,
                       anchor_score=44.0, line_score=310.0, confidence=0.625, width=640,
                       height=480, tracked=True, raw_valid=True, raw_anchor_x=199.0,
                       raw_bottom_x=305.0)
    back = R.msg_to_detection(R.detection_to_msg(det))
    for f in dataclasses.fields(RowDetection):
        want = getattr(det, f.name)
        assert want != getattr(defaults, f.name), f.name
        assert getattr(back, f.name) == pytest.approx(want), f.name
        assert type(getattr(back, f.name)) is type(want), f.name


def test_error_texts_name_the_problem():
    with pytest.raises(ValueError) as exc:
        R.numpy_to_image(np.zeros((2, 2), np.uint8), 'yuv422')
    assert str(exc.value) == ("unsupported image encoding 'yuv422'; supported: "
                              + ', '.join(R.SUPPORTED_ENCODINGS))
    msg = R.numpy_to_image(np.zeros((4, 5), np.uint8), 'mono8')
    msg.data = msg.data + b'\x00' * 3
    with pytest.raises(ValueError, match=r'has 23 B, more than step x height = 20 B \(5x4, '
                                         r'step 5, mono8\)'):
        R.image_to_numpy(msg)
    f32 = R.numpy_to_image(np.zeros((3, 3), np.float32), '32FC1')
    with pytest.raises(ValueError, match=r"^cannot convert encoding '32FC1' to bgr8$"):
        R.to_bgr8(f32)
    with pytest.raises(ValueError, match=r"^format must be 'jpeg' or 'png', got 'bmp'$"):
        R.bgr8_to_compressed(_frame(), 'bmp')


def test_a_big_endian_frame_comes_back_native_and_unchanged():
    vals = np.array([[0, 1, 258], [65535, 4660, 43981]], dtype=np.uint16)
    msg = Image(height=2, width=3, encoding='mono16', is_bigendian=1, step=6,
                data=vals.astype('>u2').tobytes())
    out = R.image_to_numpy(msg)
    assert out.dtype == np.dtype(np.uint16) and out.dtype.isnative
    np.testing.assert_array_equal(out, vals)
    f = np.array([[0.5, -2.0]], dtype=np.float32)
    msg = Image(height=1, width=2, encoding='32FC1', is_bigendian=1, step=8,
                data=f.astype('>f4').tobytes())
    out = R.image_to_numpy(msg)
    assert out.dtype == np.dtype(np.float32)
    np.testing.assert_array_equal(out, f)


def test_is_compressed_only_for_format_without_encoding():
    assert R.is_compressed(CompressedImage())
    assert not R.is_compressed(Image())
    assert not R.is_compressed(types.SimpleNamespace(format='jpeg', encoding='bgr8', data=b''))
    assert not R.is_compressed(types.SimpleNamespace(data=b''))


@pytest.mark.parametrize('fmt', ['png', 'jpeg'])
def test_compressed_data_as_bytes_str_list_or_tuple_decodes_alike(fmt):
    bgr = _frame()
    msg = R.bgr8_to_compressed(bgr, fmt)
    ref = R.compressed_to_bgr8(msg)
    raw = bytes(msg.data)
    for data in (raw.decode('latin-1'), list(raw), tuple(raw), bytearray(raw)):
        np.testing.assert_array_equal(
            R.compressed_to_bgr8(CompressedImage(format=fmt, data=data)), ref)
    # a message without a format field (a bare duck type) decodes by its magic bytes
    np.testing.assert_array_equal(R.compressed_to_bgr8(types.SimpleNamespace(data=raw)), ref)


@pytest.mark.parametrize('fmt', ['png', 'jpeg'])
def test_a_truncated_payload_is_named_by_its_kind(fmt):
    raw = bytes(R.bgr8_to_compressed(_frame(), fmt).data)
    cut = CompressedImage(format=f'bgr8; {fmt} compressed bgr8', data=raw[:40])
    with pytest.raises(ValueError, match=rf'^cannot decode the {fmt} CompressedImage \(40 B, '
                                         rf"format 'bgr8; {fmt} compressed bgr8'\): truncated"):
        R.compressed_to_bgr8(cut)


@pytest.mark.parametrize('shape', [(1, 7), (7, 1), (1, 1)])
def test_one_pixel_wide_or_high_frames_decode(shape):
    bgr = _frame(*shape)
    out = R.compressed_to_bgr8(R.bgr8_to_compressed(bgr, 'png'))
    np.testing.assert_array_equal(out, bgr)


def test_the_decoded_size_bound_is_inclusive(monkeypatch):
    msg = R.bgr8_to_compressed(_frame(48, 64), 'png')
    monkeypatch.setattr(R, 'MAX_DECODED_PIXELS', 48 * 64)
    assert R.compressed_to_bgr8(msg).shape == (48, 64, 3)
    monkeypatch.setattr(R, 'MAX_DECODED_PIXELS', 48 * 64 - 1)
    with pytest.raises(ValueError, match=r'^decoded frame 64x48 exceeds 3071 px$'):
        R.compressed_to_bgr8(msg)
    # width x height, not a ratio or one side squared
    monkeypatch.setattr(R, 'MAX_DECODED_PIXELS', 48 * 48)
    with pytest.raises(ValueError, match='exceeds'):
        R.compressed_to_bgr8(msg)
    tall = R.bgr8_to_compressed(_frame(64, 48), 'png')
    monkeypatch.setattr(R, 'MAX_DECODED_PIXELS', 64 * 48 - 1)
    with pytest.raises(ValueError, match=r'^decoded frame 48x64 exceeds'):
        R.compressed_to_bgr8(tall)


def test_the_encoder_writes_jpeg_by_default_at_the_quality_asked_and_keeps_the_header():
    bgr = _frame(96, 128)
    msg = R.bgr8_to_compressed(bgr)
    assert msg.format == 'jpeg' and bytes(msg.data)[:3] == b'\xff\xd8\xff'
    png = R.bgr8_to_compressed(bgr, 'png')
    assert png.format == 'png' and bytes(png.data)[:8] == b'\x89PNG\r\n\x1a\n'
    sizes = [len(R.bgr8_to_compressed(bgr, 'jpeg', quality=q).data) for q in (10, 50, 95)]
    assert sizes == sorted(sizes) and sizes[0] < 0.7 * sizes[2]
    assert len(png.data) == len(R.bgr8_to_compressed(bgr, 'png', quality=10).data)  # lossless
    assert isinstance(msg.header, Header) and msg.header.frame_id == ''
    h = Header(frame_id='camera_optical')
    h.stamp.secs = 7
    kept = R.bgr8_to_compressed(bgr, 'png', header=h)
    assert kept.header.frame_id == 'camera_optical' and kept.header.stamp.secs == 7
