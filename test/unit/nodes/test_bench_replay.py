"""croprow bench --ros / croprow replay helpers: the bag round trip, the cmd_vel matching, xwd."""

import numpy as np
import pytest

from croprow_ros1.nodes import bench_ros, replay


def test_parse_size():
    assert bench_ros.parse_size('1280x720') == (1280, 720)
    for bad in ('1280', 'ax720', '4x4', '100000x10'):
        with pytest.raises(ValueError, match='size'):
            bench_ros.parse_size(bad)


@pytest.mark.parametrize('compressed', [False, True])
def test_bag_round_trip(tmp_path, compressed):
    frames = bench_ros.field_frames((160, 120))[:3]
    n = bench_ros.write_bag(tmp_path / 'b.bag', frames, rate=10.0, compressed=compressed,
                            seconds=0.5)
    assert n == 5
    images, info, topic = bench_ros.read_bag(tmp_path / 'b.bag')
    assert len(images) == 5 and info.width == 160 and info.height == 120
    assert topic.endswith('/compressed') == compressed
    from croprow_ros1.nodes.ros_image import any_to_bgr8

    back = any_to_bgr8(images[1])
    assert back.shape == (120, 160, 3)
    assert np.abs(back.astype(int) - frames[1]).mean() < (6 if compressed else 1e-9)
    stamps = [m.header.stamp.to_nsec() for m in images]
    assert np.allclose(np.diff(stamps), 1e8)


def test_cmd_latency_matches_the_twist_that_carries_the_row():
    # row at t=1.000 (stamp 0.980), its follow twist at 1.002, then a timer tick with the OLD
    # twist at 1.003 and the fresh one at 1.004: the latency is 1.004 - 0.980
    rows = [(1.000, 0.980), (1.100, 1.080)]
    follows = [(1.002, 0.5, 0.1), (1.103, 0.5, 0.2)]
    cmds = [(1.003, 0.5, 0.0), (1.004, 0.5, 0.1), (1.050, 0.5, 0.1), (1.104, 0.5, 0.2)]
    lat = bench_ros.match_cmd_latencies(rows, follows, cmds, {0.980, 1.080})
    assert lat == pytest.approx([24.0, 24.0])
    # a row whose twist never reaches cmd_vel (not FOLLOWING) is not counted
    lat = bench_ros.match_cmd_latencies(rows, follows, cmds[:2], {0.980, 1.080})
    assert lat == pytest.approx([24.0])


def test_cmd_latency_allows_twists_that_overtake_their_row():
    # each topic has its own connection: the follow twist (1.0002) and its cmd_vel (1.0003) may
    # reach the benchmark before the row itself (1.0004); they still answer that row, not the
    # next row's twists 0.1 s later
    rows = [(1.0004, 0.980), (1.1004, 1.080)]
    follows = [(1.0002, 0.5, 0.1), (1.1010, 0.5, 0.2)]
    cmds = [(1.0003, 0.5, 0.1), (1.050, 0.5, 0.1), (1.1011, 0.5, 0.2)]
    lat = bench_ros.match_cmd_latencies(rows, follows, cmds, {0.980, 1.080})
    assert lat == pytest.approx([20.4, 21.1])
    # a twist 20 ms before its row is an older one, not this row's
    lat = bench_ros.match_cmd_latencies([(1.0204, 0.980)], follows[:1], cmds[:1], {0.980})
    assert lat == []


def test_read_xwd_lsb_first_32bpp():
    h, w = 3, 4
    hdr = np.zeros(25, '>u4')
    hdr[0], hdr[1], hdr[2], hdr[3], hdr[4], hdr[5] = 100, 7, 2, 24, w, h
    hdr[7], hdr[11], hdr[12], hdr[19] = 0, 32, w * 4, 0
    px = np.zeros((h, w, 4), np.uint8)
    px[..., 0], px[..., 1], px[..., 2] = 10, 20, 30  # B, G, R, x
    img = replay.read_xwd(hdr.tobytes() + px.tobytes())
    assert img.shape == (h, w, 3) and tuple(img[1, 2]) == (10, 20, 30)
    hdr[2] = 1
    with pytest.raises(ValueError, match='unsupported'):
        replay.read_xwd(hdr.tobytes() + px.tobytes())
