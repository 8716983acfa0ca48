"""Ground truth from labels: line geometry at every angle, the scan-space size as a parameter, the
band-Hough split and the joins of broken or kinked rows (mutation survivors of ground_truth.py)."""

import math

import cv2
import numpy as np
import pytest

from croprow_ros1.evaluation import ground_truth as gtm
from croprow_ros1.evaluation.ground_truth import (
    GTParams,
    LabelError,
    binarize_label,
    central_row_from_label,
    draw_ground_truth,
    extract_lines,
    load_label,
)


def _label(lines, size=512, width=6):
    img = np.zeros((size, size), np.uint8)
    for (x0, y0), (x1, y1) in lines:
        cv2.line(img, (x0, y0), (x1, y1), 255, width)
    return img


def _lines(lines, **kw):
    return extract_lines(binarize_label(_label(lines, **kw)))


# ---- one straight line at any angle -------------------------------------------------------------
@pytest.mark.parametrize("angle", [5, 20, 35, 50, 65, 80, 100, 115, 130, 145, 160, 175])
def test_a_straight_line_at_any_angle_keeps_its_heading(angle):
    # a rotated crop: the line through the centre at `angle` deg from the image x axis; the
    # heading (angle to the vertical, positive when the bottom end is right of the top end) is
    # 90 - angle whichever way the eigen solver orients the direction
    r = math.radians(angle)
    u = np.array([math.cos(r), math.sin(r)])
    p0, p1 = np.rint(256 - 240 * u).astype(int), np.rint(256 + 240 * u).astype(int)
    (ln,) = _lines([(tuple(p0), tuple(p1))])
    assert ln.dy >= 0 and math.hypot(ln.dx, ln.dy) == pytest.approx(1.0)
    assert ln.heading_error_deg == pytest.approx(90.0 - angle, abs=0.3)
    # the end points are the labelled extent, top first, and the line passes through them
    assert ln.y0 <= ln.y1 and ln.length == pytest.approx(480, abs=8)
    assert ln.x_at(ln.y1) == pytest.approx(ln.x1, abs=1e-6)
    assert ln.x_at(256) == pytest.approx(256, abs=1.0)
    gt = central_row_from_label(_label([(tuple(p0), tuple(p1))]))
    assert gt.heading_error_deg == pytest.approx(90.0 - angle, abs=0.3)
    assert gt.a == pytest.approx(math.tan(math.radians(90.0 - angle)), rel=0.02)
    assert gt.b == pytest.approx(256 - gt.a * 256, abs=1.5 * max(1.0, abs(gt.a)))


def test_a_horizontal_line_points_right_and_has_no_bottom_crossing():
    (ln,) = _lines([((50, 300), (450, 300))])
    assert (ln.dx, ln.dy) == (1.0, 0.0) and ln.heading_error_deg == 90.0
    assert ln.x0 < ln.x1 and ln.y0 == ln.y1 == 300
    assert math.isinf(ln.a) and math.isnan(ln.b)
    assert math.isnan(ln.x_at(100)) and math.isnan(ln.bottom_x) and math.isnan(ln.top_x)
    # as the only line it is no row; beside a row it is not a candidate
    with pytest.raises(LabelError, match="no crop-row line"):
        central_row_from_label(_label([((50, 300), (450, 300))]))
    gt = central_row_from_label(_label([((50, 300), (450, 300)), ((100, 0), (110, 511))]))
    assert len(gt.lines) == 1 and gt.bottom_x == pytest.approx(110, abs=1.5)


def test_n_pixels_counts_the_line_pixels():
    lab = _label([((200, 20), (230, 490))])
    (ln,) = extract_lines(binarize_label(lab))
    assert ln.n_pixels == int(binarize_label(lab).sum())


# ---- the scan-space size is a parameter ---------------------------------------------------------
def test_the_scan_size_parameter_scales_every_result():
    # converging rows (split), a broken row (collinear join) and a kinked row (chained), read at
    # size 512 and at size 256: same headings, half the positions, the bottom at y = 255
    rows = [((256, 0), (60, 511)), ((256, 0), (256, 511)), ((256, 0), (452, 511))]
    broken = [((430, 0), (450, 200)), ((456, 260), (480, 511))]
    lab = _label(rows + broken)
    big = central_row_from_label(lab)
    small = central_row_from_label(lab, GTParams(size=256, min_area=15, min_length=15.0,
                                                 band_half_width=2.5, chain_gap=24.0,
                                                 collinear_dist=3.0))
    assert (small.width, small.height) == (256, 256)
    assert len(big.lines) == len(small.lines) == 4
    assert small.central.height == 256
    assert small.bottom_x == pytest.approx(big.bottom_x / 2, abs=1.5)
    assert small.heading_error_deg == pytest.approx(big.heading_error_deg, abs=0.5)
    assert small.lateral_offset_px == pytest.approx(small.bottom_x - 128)
    for s, b in zip(small.lines, big.lines):
        assert s.height == 256
        assert s.bottom_x == pytest.approx(s.x_at(255))
        assert s.bottom_x == pytest.approx(b.bottom_x / 2, abs=2.0)
    # the binarised mask is the parameter's size
    assert binarize_label(lab, GTParams(size=256)).shape == (256, 256)


def test_params_reach_the_line_extraction():
    # a component of 100 px is a row with the default min_area (60) and a speck with 150
    lab = np.zeros((512, 512), np.uint8)
    lab[300:350, 250:252] = 255
    assert len(central_row_from_label(lab).lines) == 1
    with pytest.raises(LabelError, match="150 px"):
        central_row_from_label(lab, GTParams(min_area=150))


# ---- joins: broken rows (collinear) and kinked rows (chained) -----------------------------------
@pytest.mark.parametrize("angle", [30, 45, 60, 75, 90, 105, 120, 135, 150])
def test_a_broken_row_at_any_angle_is_one_line(angle):
    r = math.radians(angle)
    u = np.array([math.cos(r), math.sin(r)])
    a0, a1 = np.rint(256 - 230 * u).astype(int), np.rint(256 - 20 * u).astype(int)
    b0, b1 = np.rint(256 + 20 * u).astype(int), np.rint(256 + 230 * u).astype(int)
    lines = _lines([(tuple(a0), tuple(a1)), (tuple(b0), tuple(b1))])
    assert len(lines) == 1
    assert lines[0].heading_error_deg == pytest.approx(90.0 - angle, abs=0.5)
    assert lines[0].length == pytest.approx(460, abs=8)


def test_parallel_dashes_a_few_pixels_apart_or_a_few_degrees_off_stay_two_lines():
    # 10 px apart: two rows, not one broken row (collinear_dist 4)
    assert len(_lines([((250, 0), (250, 230)), ((260, 280), (260, 511))])) == 2
    # 6 deg apart through one point: two rows (collinear_deg 3)
    t = math.tan(math.radians(6.0))
    top = ((256, 0), (256, 230))
    bot = ((256, 280), (round(256 + t * 231), 511))
    assert len(_lines([top, bot])) == 2
    # 1 deg off and 2 px apart: one row
    t = math.tan(math.radians(1.0))
    assert len(_lines([top, ((258, 280), (round(258 + t * 231), 511))])) == 1


def test_a_kinked_row_lying_across_the_image_is_one_line():
    # a rotated crop: the two segments' directions point opposite ways along x (dy >= 0 for both)
    lines = _lines([((0, 240), (256, 275)), ((256, 275), (511, 240))])
    assert len(lines) == 1 and lines[0].length == pytest.approx(511, abs=8)


def test_two_rows_converging_at_a_small_angle_stay_two_lines():
    # 20 px apart at the bottom, one component near the top: overlapping along their direction
    # and near each other at the middle; rows, not one polyline
    for bl, br in ((246, 266), (236, 276)):
        lines = _lines([((256, 0), (bl, 511)), ((256, 0), (br, 511))])
        assert sorted(round(ln.bottom_x) for ln in lines) == pytest.approx([bl, br], abs=2)


def test_a_polyline_with_a_lateral_jump_at_the_joint_is_two_lines():
    # the pieces meet end to end in the same direction, but 20 px apart sideways at the joint
    # (> chain_max_lateral_share * chain_gap = 16): two rows, though one component (a bridge)
    lab = _label([((240, 0), (240, 250)), ((262, 262), (262, 511)), ((240, 250), (262, 262))],
                 width=6)
    lines = extract_lines(binarize_label(lab))
    assert len(lines) == 2
    assert sorted(round(ln.bottom_x) for ln in lines) == pytest.approx([240, 262], abs=2)


# ---- the band-Hough split ----------------------------------------------------------------------
@pytest.mark.parametrize("p0,p1", [((500, 0), (500, 511)), ((11, 500), (500, 11)),
                                   ((0, 0), (511, 511)), ((5, 0), (5, 511)),
                                   ((511, 300), (300, 511))])
def test_best_band_finds_a_line_anywhere_in_the_image(p0, p1):
    u = np.subtract(p1, p0) / np.hypot(*np.subtract(p1, p0))
    for width in (1, 7):  # 1 px and 9 px wide (cv2.line draws 7 as 9)
        img = np.zeros((512, 512), np.uint8)
        cv2.line(img, p0, p1, 1, width)
        ys, xs = np.nonzero(img)
        pts = np.stack([xs, ys], axis=1).astype(np.float64)
        c, d, count = gtm._best_band(pts, GTParams(), 512)
        perp = (pts - c) @ np.array([-d[1], d[0]])
        cos = abs(float(d @ u))
        if width == 1:  # the whole line in one band (the first of the equal bands)
            assert count == len(pts) and np.abs(perp).max() <= GTParams().band_half_width
            assert cos > math.cos(math.radians(2.0))
        else:           # as wide as the band: the band on it, along it (0.5 deg grid)
            assert count >= 0.9 * len(pts) and abs(float(np.median(perp))) <= 1.0
            assert cos > math.cos(math.radians(0.3))


def test_a_merged_component_is_split_into_every_row_it_holds():
    # four rows converging to one apex and a fifth crossing them: the peel order must not lose a
    # row, and the bits of other rows inside a peeled band go back to the remaining pixels
    bottoms = [40, 180, 330, 470]
    rows = [((256, 0), (b, 511)) for b in bottoms]
    lines = _lines([*rows, ((0, 380), (511, 420))])
    heads = sorted(round(ln.heading_error_deg) for ln in lines)
    assert len(lines) == 5, heads
    steep = sorted(ln.bottom_x for ln in lines if abs(ln.heading_error_deg) < 60)
    assert steep == pytest.approx(bottoms, abs=3)
    flat = [ln for ln in lines if abs(ln.heading_error_deg) >= 60]
    (f,) = flat
    assert f.length == pytest.approx(512, abs=10)
    assert f.n_pixels >= 0.9 * 6 * 512                            # crossings given back to it


def test_split_pieces_shorter_than_min_length_are_dropped_and_the_rest_kept():
    # a merged "T": a long row and a 20 px stub off its side; the stub is no row
    lab = _label([((256, 0), (256, 511)), ((259, 300), (279, 300))])
    lines = extract_lines(binarize_label(lab))
    assert len(lines) == 1 and lines[0].bottom_x == pytest.approx(256, abs=1)


# ---- files and labels -----------------------------------------------------------------------
def test_load_label_reads_grayscale_and_rejects_unreadable_files(tmp_path):
    rgb = np.zeros((4, 5, 3), np.uint8)
    rgb[1, 2] = (0, 0, 255)
    cv2.imwrite(str(tmp_path / "c.png"), rgb)
    lab = load_label(tmp_path / "c.png")
    assert lab.shape == (4, 5) and lab[1, 2] == 76 and lab[0, 0] == 0   # BT.601 grey of red
    cv2.imwrite(str(tmp_path / "one.png"), np.full((1, 1), 255, np.uint8))
    assert load_label(tmp_path / "one.png").shape == (1, 1)
    (tmp_path / "bad.jpg").write_bytes(b"not an image")
    with pytest.raises(LabelError, match=r"not a readable image: .*bad\.jpg"):
        load_label(tmp_path / "bad.jpg")


def test_binarize_label_upscales_by_nearest_neighbour_and_rejects_4d_arrays():
    lab = np.array([[0, 255, 0, 255], [255, 0, 255, 0], [0, 0, 255, 255], [255, 255, 0, 0]],
                   np.uint8)
    m = binarize_label(lab)
    assert np.array_equal(m, np.kron(lab > 127, np.ones((128, 128), np.uint8)))
    with pytest.raises(LabelError, match=r"got shape \(2, 2, 2, 2\)"):
        binarize_label(np.full((2, 2, 2, 2), 255, np.uint8))


def test_the_central_row_must_reach_the_lower_half_unless_none_does():
    # a row ending exactly at the lower-half bound counts; one ending just above it does not
    size = 512
    reach_y = round(0.5 * (size - 1))                              # 256 (min_reach 0.5)
    lab = _label([((256, 0), (256, reach_y)), ((120, 0), (60, 511))], width=1)
    gt = central_row_from_label(lab, GTParams(min_area=20))
    assert gt.central.y1 >= 255.5 and gt.bottom_x == pytest.approx(256, abs=1)
    lab = _label([((256, 0), (256, 250)), ((120, 0), (60, 511))], width=1)
    gt = central_row_from_label(lab, GTParams(min_area=20))
    assert gt.bottom_x == pytest.approx(60, abs=1)
    # no line reaches the lower half (a far-field crop): the nearest of all is taken
    lab = _label([((256, 0), (256, 200)), ((120, 0), (60, 200))], width=1)
    gt = central_row_from_label(lab, GTParams(min_area=20))
    assert gt.bottom_x == pytest.approx(256, abs=1)


# ---- the overlay's detection caption --------------------------------------------------------
def test_overlay_writes_the_detection_caption_in_red_beside_the_gt_caption():
    from croprow_ros1.perception.detection import RowDetection

    gt = central_row_from_label(_label([((256, 0), (256, 511))]))
    det = RowDetection.from_points(400.0, 0.0, 480.0, 511.0)        # its line far right
    ov = draw_ground_truth(None, gt, det)
    red = np.all(ov == (0, 0, 255), axis=2)
    cap = red[24:42, 0:250]
    assert cap.sum() > 40 and red[24:42, 0:6].sum() == 0           # text from x = 6 on
    rows = np.flatnonzero(cap.any(axis=1)) + 24
    assert rows.min() >= 25 and rows.max() <= 38                    # baseline at y = 36
    green = np.all(ov == (0, 255, 0), axis=2)
    assert green[4:20, 6:160].sum() > 40                            # the GT caption above it
    assert not green[24:42, 0:200].any()
    # the caption's text changes with the detection
    other = draw_ground_truth(None, gt, RowDetection.from_points(400.0, 0.0, 440.0, 511.0))
    assert not np.array_equal(red[24:42, :250], np.all(other == (0, 0, 255), axis=2)[24:42, :250])


def test_overlay_scales_the_image_by_area_tints_exactly_and_antialiases():
    from types import SimpleNamespace

    gt = central_row_from_label(_label([((256, 0), (256, 511))]))
    # a 3x image with every third column white: area averaging gives an even grey (255 / 3),
    # point sampling would alias it to black or white
    img = np.zeros((1536, 1536), np.uint8)
    img[:, 2::3] = 255
    ov = draw_ground_truth(img, gt)
    assert np.all(ov[300, 40:60] == 85)
    # the tint: 0.5 * grey + 0.5 * (255, 80, 0), truncated (grey 101: 178, 90, 50)
    mask = np.zeros((4, 4), np.uint8)
    mask[3, 0] = 1                                   # one cell: nearest-neighbour, 128 px square
    ov = draw_ground_truth(np.full((512, 512, 3), 101, np.uint8), gt, mask=mask)
    assert tuple(ov[400, 10]) == (178, 90, 50)
    tinted = np.all(ov == (178, 90, 50), axis=2)
    assert tinted[384:, :128].all() and not tinted[:384].any() and not tinted[:, 128:].any()
    # lines and captions are anti-aliased: pixels between the colour and the background
    ov = draw_ground_truth(None, gt)
    cap = ov[4:22, 6:200, 1]
    assert ((cap > 0) & (cap < 255)).sum() > 50
    row = ov[300, 240:272, 1]
    assert ((row > 0) & (row < 255)).any()
    # a detection-like object without a validity flag is not drawn
    loose = SimpleNamespace(anchor_x=400.0, anchor_y=0.0, bottom_x=480.0, bottom_y=511.0,
                            heading_error_deg=5.0)
    assert not np.all(draw_ground_truth(None, gt, loose) == (0, 0, 255), axis=2).any()


def test_edge_cases_of_extraction_and_choice():
    # a component of exactly min_area pixels is a row, one pixel less is a speck
    lab = np.zeros((512, 512), np.uint8)
    lab[300:330, 250:252] = 255                      # 60 px
    assert len(central_row_from_label(lab).lines) == 1
    lab[329, 251] = 0                                # 59 px
    with pytest.raises(LabelError, match="no crop-row line"):
        central_row_from_label(lab)
    # the error texts
    with pytest.raises(LabelError) as err:
        central_row_from_label(np.zeros((8, 8), np.uint8))
    assert str(err.value) == "label holds no white pixels (no crop-row line)"
    # a row ending one pixel above the lower half (y = 255 < 0.5 * 511) does not reach it
    lab = _label([((256, 0), (256, 255)), ((120, 0), (60, 511))], width=1)
    assert central_row_from_label(lab, GTParams(min_area=20)).bottom_x == pytest.approx(60, abs=1)
