"""sensor_msgs/Image <-> numpy (croprow_ros1.nodes.ros_image) and RowDetection -> CropRow."""

import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip('sensor_msgs.msg')
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from croprow_ros1.nodes.ros_image import (
    SUPPORTED_ENCODINGS,
    detection_to_msg,
    image_to_numpy,
    msg_to_detection,
    numpy_to_image,
    to_bgr8,
    to_mask,
)
from croprow_ros1.perception.detection import RowDetection

CHANNELS = {'mono8': 1, 'bgr8': 3, 'rgb8': 3, 'bgra8': 4, 'rgba8': 4, 'mono16': 1}


def _msg(arr, encoding, pad=0, bigendian=False):
    """Hand-built Image with `pad` bytes of row padding (as a camera driver may send)."""
    arr = np.asarray(arr)
    h, w = arr.shape[:2]
    dt = arr.dtype.newbyteorder('>' if bigendian else '<') if arr.dtype.itemsize > 1 else arr.dtype
    rows = np.ascontiguousarray(arr.astype(dt)).reshape(h, -1).view(np.uint8)
    rows = np.concatenate([rows, np.full((h, pad), 0xAB, np.uint8)], axis=1)
    m = Image(height=h, width=w, encoding=encoding, is_bigendian=int(bigendian),
              step=rows.shape[1])
    m.data = rows.tobytes()
    return m


def _array(encoding, h=5, w=7, seed=0):
    rng = np.random.default_rng(seed)
    c = CHANNELS[encoding]
    dtype = np.uint16 if encoding == 'mono16' else np.uint8
    shape = (h, w) if c == 1 else (h, w, c)
    return rng.integers(0, np.iinfo(dtype).max + 1, size=shape, dtype=dtype)


@pytest.mark.parametrize('encoding', sorted(CHANNELS))
@pytest.mark.parametrize('pad', [0, 3])
def test_roundtrip_with_row_padding(encoding, pad):
    arr = _array(encoding)
    out = image_to_numpy(_msg(arr, encoding, pad=pad))
    assert out.dtype == arr.dtype and out.shape == arr.shape
    np.testing.assert_array_equal(out, arr)
    assert out.flags['C_CONTIGUOUS']


def test_mono16_big_endian_is_converted_to_native():
    arr = np.array([[1, 256], [0xABCD, 0xFFFF]], np.uint16)
    out = image_to_numpy(_msg(arr, 'mono16', bigendian=True))
    assert out.dtype.isnative
    np.testing.assert_array_equal(out, arr)


def test_numpy_to_image_roundtrip_and_header():
    arr = _array('bgr8', 4, 6)
    header = Header(frame_id='cam')
    m = numpy_to_image(arr, 'bgr8', header)
    assert (m.height, m.width, m.step, m.encoding, m.is_bigendian) == (4, 6, 18, 'bgr8', 0)
    assert m.header.frame_id == 'cam'
    np.testing.assert_array_equal(image_to_numpy(m), arr)
    # survives genpy serialisation (what rospy sends on the wire)
    from io import BytesIO

    buf = BytesIO()
    m.serialize(buf)
    back = Image()
    back.deserialize(buf.getvalue())
    np.testing.assert_array_equal(image_to_numpy(back), arr)


def test_numpy_to_image_accepts_hw1_for_mono():
    arr = _array('mono8')
    np.testing.assert_array_equal(image_to_numpy(numpy_to_image(arr[:, :, None], 'mono8')), arr)


def test_to_bgr8_channel_orders():
    bgr = _array('bgr8')
    np.testing.assert_array_equal(to_bgr8(_msg(bgr, 'bgr8')), bgr)
    np.testing.assert_array_equal(to_bgr8(_msg(bgr[:, :, ::-1], 'rgb8')), bgr)
    alpha = np.full((*bgr.shape[:2], 1), 7, np.uint8)
    np.testing.assert_array_equal(to_bgr8(_msg(np.concatenate([bgr, alpha], 2), 'bgra8')), bgr)
    rgba = np.concatenate([bgr[:, :, ::-1], alpha], 2)
    np.testing.assert_array_equal(to_bgr8(_msg(rgba, 'rgba8')), bgr)
    mono = _array('mono8')
    out = to_bgr8(_msg(mono, 'mono8'))
    assert out.shape == (*mono.shape, 3)
    np.testing.assert_array_equal(out[:, :, 1], mono)
    m16 = _array('mono16')
    np.testing.assert_array_equal(to_bgr8(_msg(m16, 'mono16'))[:, :, 0], (m16 >> 8).astype(np.uint8))


def test_to_mask():
    mono = _array('mono8')
    out = to_mask(_msg(mono, 'mono8'))
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, mono / 255.0, rtol=1e-6)
    m16 = np.array([[0, 65535]], np.uint16)
    np.testing.assert_allclose(to_mask(_msg(m16, 'mono16')), [[0.0, 1.0]])
    f = np.array([[np.nan, 2.0, -1.0, 0.25]], np.float32)
    np.testing.assert_allclose(to_mask(_msg(f, '32FC1')), [[0.0, 1.0, 0.0, 0.25]])
    with pytest.raises(ValueError, match='single-channel'):
        to_mask(_msg(_array('bgr8'), 'bgr8'))


@pytest.mark.parametrize('mutate, match', [
    (lambda m: setattr(m, 'encoding', 'yuv422'), 'unsupported image encoding'),
    (lambda m: setattr(m, 'step', 2), 'step'),
    (lambda m: setattr(m, 'data', m.data[:-10]), 'expected at least'),
    (lambda m: setattr(m, 'height', 0), 'empty'),
    (lambda m: setattr(m, 'data', b''), 'expected at least'),
    (lambda m: setattr(m, 'data', m.data + bytes(5)), 'misdescribes'),
    (lambda m: setattr(m, 'height', m.height - 1), 'misdescribes'),
])
def test_bad_input_raises_value_error(mutate, match):
    m = _msg(_array('bgr8'), 'bgr8')
    mutate(m)
    with pytest.raises(ValueError, match=match):
        image_to_numpy(m)


def test_last_row_without_padding_is_accepted():
    arr = _array('mono8', 3, 4)
    m = _msg(arr, 'mono8', pad=2)
    m.data = m.data[:-2]
    np.testing.assert_array_equal(image_to_numpy(m), arr)


@pytest.mark.parametrize('arr, encoding, match', [
    (np.zeros((4, 4), np.uint8), 'bgr8', 'channel'),
    (np.zeros((4, 4, 3), np.float32), 'bgr8', 'dtype'),
    (np.zeros((4,), np.uint8), 'mono8', 'array'),
    (np.zeros((0, 4), np.uint8), 'mono8', 'empty'),
    (np.zeros((4, 4), np.uint8), 'jpeg', 'unsupported'),
])
def test_numpy_to_image_rejects(arr, encoding, match):
    with pytest.raises(ValueError, match=match):
        numpy_to_image(arr, encoding)


@settings(max_examples=40, deadline=None)
@given(h=st.integers(1, 9), w=st.integers(1, 9), pad=st.integers(0, 5),
       encoding=st.sampled_from(sorted(CHANNELS)), big=st.booleans(), seed=st.integers(0, 99))
def test_roundtrip_property(h, w, pad, encoding, big, seed):
    arr = _array(encoding, h, w, seed)
    np.testing.assert_array_equal(image_to_numpy(_msg(arr, encoding, pad, big)), arr)


def test_supported_encodings_listed():
    assert set(CHANNELS) <= set(SUPPORTED_ENCODINGS)


# ---- RowDetection -> croprow_ros1/CropRow (needs the catkin-generated messages) ----------------

def _crop_row_msgs():
    try:
        import croprow_ros1.msg  # noqa: F401
    except ImportError:
        if os.environ.get('CROPROW_REQUIRE_ROS') == '1':
            raise
        pytest.skip('croprow_ros1.msg not built (source .ws/devel/setup.bash)')


def test_detection_to_msg_maps_every_field():
    _crop_row_msgs()
    det = RowDetection.from_points(250.0, 0.0, 300.0, 511.0, shifts=1, eor_raw=120.0,
                                   anchor_score=55.0, line_score=300.0, confidence=0.7)
    det.eor_filtered, det.eor_detected = 118.5, True
    header = Header(frame_id='cam')
    header.stamp.secs, header.stamp.nsecs = 12, 345
    m = detection_to_msg(det, header)
    assert m.header.frame_id == 'cam' and m.header.stamp.nsecs == 345
    assert m.valid and m.shifts == 1 and m.eor_detected
    assert (m.width, m.height) == (512, 512)
    assert m.anchor_x == pytest.approx(250.0) and m.bottom_y == pytest.approx(511.0)
    assert m.heading_error_rad == pytest.approx(det.heading_error_rad, rel=1e-6)
    assert m.heading_error_deg == pytest.approx(det.heading_error_deg, rel=1e-6)
    assert m.lateral_offset_px == pytest.approx(44.0)
    assert m.lateral_offset_norm == pytest.approx(44.0 / 256.0, rel=1e-6)
    assert (m.eor_raw, m.eor_filtered) == (pytest.approx(120.0), pytest.approx(118.5))
    assert (m.anchor_score, m.line_score, m.confidence) == (
        pytest.approx(55.0), pytest.approx(300.0), pytest.approx(0.7))
    # every RowDetection field survives the round trip through the message
    back = msg_to_detection(m)
    for name, value in det.as_dict().items():
        got = getattr(back, name)
        if isinstance(value, float):
            assert got == pytest.approx(value, rel=1e-6, nan_ok=True), name
        else:
            assert got == value, name
    # and the wire format
    from io import BytesIO

    buf = BytesIO()
    m.serialize(buf)
    assert len(buf.getvalue()) > 0


def test_detection_to_msg_invalid_is_nan():
    _crop_row_msgs()
    m = detection_to_msg(RowDetection.invalid(shifts=3, anchor_score=2.0))
    assert not m.valid and m.shifts == 3
    assert math.isnan(m.anchor_x) and math.isnan(m.heading_error_rad)
    assert math.isnan(m.lateral_offset_norm) and math.isnan(m.eor_filtered)
    assert m.anchor_score == pytest.approx(2.0) and m.confidence == 0.0


@pytest.mark.parametrize('generic, named', [('8UC3', 'bgr8'), ('8UC4', 'bgra8'), ('8UC1', 'mono8'),
                                            ('16UC1', 'mono16')])
def test_generic_encodings_convert_like_their_named_twins(generic, named):
    """OpenCV-style encodings (8UC3 = BGR, as cv_bridge writes them) convert as the named ones."""
    arr = _array(named)
    out = to_bgr8(_msg(arr, generic))
    assert out.dtype == np.uint8 and out.shape == (*arr.shape[:2], 3)
    np.testing.assert_array_equal(out, to_bgr8(_msg(arr, named)))


@pytest.mark.parametrize('wrap', [lambda b: b.decode('latin-1'), list, tuple])
def test_data_as_str_or_list_is_read(wrap):
    """genpy may hand uint8[] over as str (Python 2 era code paths) or as a list of ints."""
    arr = _array('bgr8')
    m = _msg(arr, 'bgr8', pad=2)
    m.data = wrap(m.data)
    np.testing.assert_array_equal(image_to_numpy(m), arr)


def test_zero_width_is_empty():
    m = _msg(_array('bgr8'), 'bgr8')
    m.width = 0
    with pytest.raises(ValueError, match='empty'):
        image_to_numpy(m)


def test_generic_mask_encodings_and_infinities():
    np.testing.assert_allclose(to_mask(_msg(np.array([[0, 51, 255]], np.uint8), '8UC1')),
                               [[0.0, 0.2, 1.0]], rtol=1e-6)
    np.testing.assert_allclose(to_mask(_msg(np.array([[65535, 0]], np.uint16), '16UC1')),
                               [[1.0, 0.0]])
    f = np.array([[np.inf, -np.inf, 0.5]], np.float32)
    np.testing.assert_array_equal(to_mask(_msg(f, '32FC1')), [[1.0, 0.0, 0.5]])


def test_numpy_to_image_writes_little_endian_with_the_right_step():
    big = np.array([[1, 258, 65535]], dtype='>u2')  # a big-endian array is accepted and swapped
    m = numpy_to_image(big, 'mono16')
    assert m.is_bigendian == 0 and m.step == 6 and m.width == 3
    assert bytes(m.data) == np.array([[1, 258, 65535]], '<u2').tobytes()
    m = numpy_to_image(big[:, :, None], 'mono16')  # (H, W, 1) for a mono encoding
    assert (m.height, m.width, m.step) == (1, 3, 6)
    col = numpy_to_image(np.zeros((4, 1, 3), np.uint8), 'bgr8')  # one pixel wide is an image
    assert (col.width, col.step) == (1, 3)
    f = numpy_to_image(np.full((2, 2), 0.5, np.float32), '32FC1')
    assert f.step == 8 and np.frombuffer(bytes(f.data), '<f4').tolist() == [0.5] * 4


@pytest.mark.parametrize('arr, encoding, match', [
    (np.zeros((4, 4, 1), np.uint8), 'bgr8', 'channel'),    # (H, W, 1) only for mono encodings
    (np.zeros((4, 4, 3), np.uint8), 'mono8', 'channel'),
    (np.zeros((4, 4), np.uint16), 'mono8', 'dtype'),       # same kind, other size
    (np.zeros((4, 4), np.int32), '32FC1', 'dtype'),        # same size, other kind
])
def test_numpy_to_image_rejects_a_mismatch(arr, encoding, match):
    with pytest.raises(ValueError, match=match):
        numpy_to_image(arr, encoding)


def test_detection_to_msg_flags_bounds_and_infinities():
    _crop_row_msgs()
    det = RowDetection.from_points(250.0, 0.0, 300.0, 511.0, confidence=0.9)
    det.tracked, det.raw_valid, det.raw_anchor_x, det.raw_bottom_x = True, True, 251.0, 301.0
    det.lateral_offset_px = math.inf                 # non-finite fields go out as nan, never inf
    m = detection_to_msg(det)
    assert math.isnan(m.lateral_offset_px) and m.tracked and m.raw_valid
    back = msg_to_detection(m)
    assert back.tracked and back.raw_valid and back.valid
    assert (back.raw_anchor_x, back.raw_bottom_x) == (pytest.approx(251.0), pytest.approx(301.0))
    assert detection_to_msg(RowDetection.invalid(shifts=0)).shifts == 0
    assert detection_to_msg(RowDetection.invalid(shifts=999)).shifts == 255
