"""sensor_msgs/CompressedImage decoding (JPEG/PNG) and the camera-input helpers."""

import numpy as np
import pytest

pytest.importorskip('sensor_msgs.msg')
cv2 = pytest.importorskip('cv2')

from sensor_msgs.msg import CompressedImage  # noqa: E402

from croprow_ros1.nodes import image_input  # noqa: E402
from croprow_ros1.nodes.ros_image import (  # noqa: E402
    any_to_bgr8,
    bgr8_to_compressed,
    compressed_to_bgr8,
    is_compressed,
    numpy_to_image,
)


def _frame(h=48, w=64):
    rng = np.random.default_rng(0)
    img = np.zeros((h, w, 3), np.uint8)
    img[:, : w // 2] = (20, 200, 40)
    img[:, w // 2:] = (120, 60, 30)
    return np.clip(img.astype(int) + rng.integers(-3, 4, img.shape), 0, 255).astype(np.uint8)


def test_png_round_trip_is_exact_and_keeps_bgr_order():
    bgr = _frame()
    msg = bgr8_to_compressed(bgr, 'png')
    assert is_compressed(msg) and msg.format == 'png'
    out = compressed_to_bgr8(msg)
    assert out.dtype == np.uint8 and out.shape == bgr.shape
    np.testing.assert_array_equal(out, bgr)


def test_jpeg_decodes_close_to_the_original():
    bgr = _frame(120, 160)
    msg = bgr8_to_compressed(bgr, 'jpeg', quality=95)
    out = any_to_bgr8(msg)
    assert out.shape == bgr.shape
    # channel order kept: the green left half stays green
    assert out[:, :80, 1].mean() > 150 and out[:, :80, 2].mean() < 80
    assert np.abs(out.astype(int) - bgr).mean() < 6


def test_image_transport_format_string_is_accepted():
    msg = bgr8_to_compressed(_frame(), 'jpeg')
    msg.format = 'rgb8; jpeg compressed bgr8'
    assert compressed_to_bgr8(msg).shape == (48, 64, 3)


def test_raw_image_still_goes_through_any_to_bgr8():
    bgr = _frame()
    np.testing.assert_array_equal(any_to_bgr8(numpy_to_image(bgr, 'bgr8')), bgr)


@pytest.mark.parametrize('data, fmt, match', [
    (b'', 'jpeg', 'empty'),
    (b'not an image at all', 'jpeg', 'neither JPEG nor PNG'),
    (b'\xff\xd8\xff\xe0' + b'\x00' * 40, 'jpeg', 'cannot decode'),
    (b'\x89PNG\r\n\x1a\n' + b'\x00' * 10, 'png', 'cannot decode'),
    (b'\x89PNG\r\n\x1a\n', '16UC1; compressedDepth', 'depth'),
])
def test_bad_compressed_data_raises_a_clear_value_error(data, fmt, match):
    msg = CompressedImage(format=fmt, data=data)
    with pytest.raises(ValueError, match=match):
        compressed_to_bgr8(msg)


def test_truncated_jpeg_is_refused_or_decoded_without_crash():
    full = bgr8_to_compressed(_frame(120, 160), 'jpeg').data
    msg = CompressedImage(format='jpeg', data=full[: len(full) // 3])
    try:
        out = compressed_to_bgr8(msg)
    except ValueError:
        return
    assert out.shape == (120, 160, 3)  # libjpeg pads a truncated scan; never a crash


def test_choose_transport():
    assert image_input.choose_transport('auto', '/cam/image_raw/compressed') == 'compressed'
    assert image_input.choose_transport('auto', '/cam/image_raw') == 'any'
    assert image_input.choose_transport('raw', '/cam/image_raw/compressed') == 'raw'
    with pytest.raises(ValueError, match='image_transport'):
        image_input.choose_transport('theora', '/x')


def test_silence_message_names_the_topic_and_the_alternatives():
    msg = image_input.silence_message(
        'segmentation', 'image', '/camera/color/image_raw', None, 5.0,
        [('/realsense/color/image_raw', 'sensor_msgs/Image'), ('/odom', 'nav_msgs/Odometry'),
         ('/robot1/overlay', 'sensor_msgs/Image'), ('/crop_row_mask', 'sensor_msgs/Image')],
        image_input.IMAGE_TYPES)
    assert '/camera/color/image_raw' in msg and 'since start' in msg
    assert '/realsense/color/image_raw' in msg and '/odom' not in msg
    assert 'overlay' not in msg and 'crop_row_mask' not in msg
    stale = image_input.silence_message(
        'controller', 'camera_info', '/cam/info', 7.5, 20.0, [('/cam/info', 'sensor_msgs/CameraInfo')],
        ('sensor_msgs/CameraInfo',))
    assert 'for 7.5 s' in stale and 'has a publisher' in stale


def test_watchdog_warns_once_per_timeout_and_stops_while_data_flows():
    dog = image_input.InputWatchdog('n', 'image', '/img', timeout=2.0,
                                     published_topics=lambda: [], start=False)
    t0 = dog._start
    assert dog.check(t0 + 1.0) is None
    first = dog.check(t0 + 2.5)
    assert first and '/img' in first
    assert dog.check(t0 + 3.0) is None          # throttled
    dog._last = t0 + 4.0                         # frames arrive again
    dog.count = 1
    assert dog.check(t0 + 5.0) is None
    assert 'for 2.5 s' in dog.check(t0 + 6.5)
