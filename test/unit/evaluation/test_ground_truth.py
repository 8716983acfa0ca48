"""Ground-truth central row: synthetic labels drawn with cv2.line and the CRDLD fixtures."""

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from croprow_ros1.evaluation.ground_truth import (
    LabelError,
    binarize_label,
    central_row_from_label,
    draw_ground_truth,
    load_label,
)

FIX = Path(__file__).resolve().parents[2] / "fixtures" / "crdld"

# checked by eye on overlays (lines drawn over the label and the image): stem -> (theta, bottom x)
EXPECTED = {
    "0": (0.88, 286.4), "17": (-1.96, 269.2), "42": (2.96, 284.2), "88": (-1.76, 242.0),
    "123": (3.28, 323.3), "160": (-1.00, 221.7), "201": (-0.79, 283.3), "249": (7.72, 345.5),
}


def _label(lines, size=512, width=6):
    img = np.zeros((size, size), np.uint8)
    for (x0, y0), (x1, y1) in lines:
        cv2.line(img, (x0, y0), (x1, y1), 255, width)
    return img


def test_synthetic_converging_rows_merge_at_top():
    # five rows meeting at (256, 0): they merge into one component near the top
    bottoms = [-200, 60, 280, 470, 700]
    lab = _label([((256, 0), (b, 511)) for b in bottoms])
    gt = central_row_from_label(lab)
    assert len(gt.lines) == 5
    assert gt.bottom_x == pytest.approx(280, abs=1.5)
    assert gt.heading_error_deg == pytest.approx(math.degrees(math.atan2(280 - 256, 511)), abs=0.3)
    assert sorted(round(ln.bottom_x) for ln in gt.lines) == pytest.approx(bottoms, abs=3)


def test_synthetic_sign_convention_and_3_channel_256_input():
    # a single row leaning left at the bottom: bottom end left of top end -> negative theta
    lab = _label([((300, 0), (200, 511))], size=512, width=8)
    small = cv2.resize(lab, (256, 256), interpolation=cv2.INTER_AREA)
    gt = central_row_from_label(np.dstack([small] * 3))
    assert gt.heading_error_deg == pytest.approx(math.degrees(math.atan2(-100, 511)), abs=0.5)
    assert gt.bottom_x == pytest.approx(200, abs=2)
    assert gt.top_x == pytest.approx(300, abs=2)


def test_synthetic_rotated_crop_parallel_rows():
    # rotated crop: rows at ~45 deg that do not converge; nearest bottom intersection wins
    lab = _label([((0, 100), (400, 511)), ((100, 0), (611, 511)), ((300, 0), (811, 511))])
    gt = central_row_from_label(lab)
    assert len(gt.lines) == 3
    assert gt.bottom_x == pytest.approx(400, abs=3)
    assert gt.heading_error_deg == pytest.approx(math.degrees(math.atan2(400, 411)), abs=0.5)


def test_synthetic_kinked_row_is_one_line():
    # a curved row labelled as two chained segments stays one row
    lab = _label([((240, 0), (250, 250)), ((250, 250), (290, 511))])
    gt = central_row_from_label(lab)
    assert len(gt.lines) == 1
    assert 250 < gt.bottom_x < 295


def test_short_far_piece_does_not_win():
    # a short segment near the top that would extrapolate to the centre is not chosen
    lab = _label([((100, 300), (120, 511)), ((500, 0), (470, 60))])
    gt = central_row_from_label(lab)
    assert gt.bottom_x == pytest.approx(120, abs=2)


def test_empty_and_bad_labels():
    with pytest.raises(LabelError, match="no white pixels"):
        central_row_from_label(np.zeros((256, 256, 3), np.uint8))
    with pytest.raises(LabelError):
        central_row_from_label(np.zeros((0,), np.uint8))
    speck = np.zeros((512, 512), np.uint8)
    speck[10:13, 10:13] = 255
    with pytest.raises(LabelError, match="no crop-row line"):
        central_row_from_label(speck)
    assert issubclass(LabelError, ValueError)
    with pytest.raises(LabelError, match="not found"):
        load_label(FIX / "label" / "does_not_exist.jpg")


def test_binarize_variants():
    m = binarize_label(np.eye(256, dtype=bool))
    assert m.shape == (512, 512) and m.dtype == np.uint8 and set(np.unique(m)) == {0, 1}
    assert binarize_label(np.full((512, 512), 120, np.uint8)).sum() == 0  # below 127


@pytest.mark.parametrize("stem", sorted(EXPECTED))
def test_fixture_labels(stem):
    gt = central_row_from_label(load_label(FIX / "label" / f"{stem}.jpg"))
    theta, bx = EXPECTED[stem]
    assert gt.heading_error_deg == pytest.approx(theta, abs=0.5)
    assert gt.bottom_x == pytest.approx(bx, abs=3.0)
    assert len(gt.lines) >= 3
    # the chosen row is the one nearest the image centre at the bottom
    assert min(abs(ln.bottom_x - 256) for ln in gt.lines) == pytest.approx(abs(gt.bottom_x - 256))
    ov = draw_ground_truth(cv2.imread(str(FIX / "image" / f"{stem}.jpg")), gt)
    assert ov.shape == (512, 512, 3)


# ---- the overlay: what is drawn where, in which colour ------------------------------------------
GREEN, YELLOW, MAGENTA, RED = (0, 255, 0), (0, 220, 255), (255, 0, 255), (0, 0, 255)


def _three_rows():
    """Three straight rows (bottoms 136, 256, 376; tops 196, 256, 316), their GT and lines."""
    lab = _label([((196, 0), (136, 511)), ((256, 0), (256, 511)), ((316, 0), (376, 511))])
    gt = central_row_from_label(lab)
    assert len(gt.lines) == 3 and gt.bottom_x == pytest.approx(256, abs=1.0)
    return gt


def _is(px, colour):
    return tuple(int(c) for c in px) == colour


def test_overlay_draws_the_central_row_thick_green_and_the_others_thin_yellow():
    gt = _three_rows()
    ov = draw_ground_truth(None, gt)
    assert ov.shape == (512, 512, 3) and ov.dtype == np.uint8
    c = gt.central
    y = 300
    x = round(c.x_at(y)) if hasattr(c, "x_at") else 256
    assert all(_is(ov[y, x + d], GREEN) for d in (-1, 0, 1))      # 3 px thick
    assert not ov[y, x + 4].any()                                   # black beyond it
    for i, ln in enumerate(gt.lines):
        if i == gt.central_index:
            continue
        xl = round(ln.top_x + (ln.bottom_x - ln.top_x) * y / 511)
        win = ov[y, xl - 4:xl + 5].astype(int)
        lit = np.flatnonzero(win.sum(axis=1) > 0)
        assert 1 <= lit.size <= 3 and lit.max() - lit.min() <= 2    # 1 px, anti-aliased
        peak = win[lit[np.argmax(win[lit].sum(axis=1))]]
        assert peak[0] == 0 and peak[2] > peak[1] > 0.7 * peak[2]   # yellow: (0, 220, 255) dimmed
    # the labelled segments' end points: filled magenta discs of radius 4
    for ln in gt.lines:
        for ex, ey in ((ln.x0, ln.y0), (ln.x1, ln.y1)):
            ex, ey = round(ex), round(ey)
            ys, xs = np.nonzero(np.all(ov[max(0, ey - 6):ey + 7, max(0, ex - 6):ex + 7]
                                       == MAGENTA, axis=2))
            assert ys.size >= 20 and ys.max() - ys.min() <= 9 and xs.max() - xs.min() <= 9
    # the caption in green in the top left corner, nothing red without a detection
    assert np.all(ov[5:22, 6:160] == GREEN, axis=2).sum() > 30
    assert not np.all(ov == RED, axis=2).any()


def test_overlay_draws_a_valid_detection_in_red_and_tints_the_mask():
    from croprow_ros1.perception.detection import RowDetection

    gt = _three_rows()
    det = RowDetection.from_points(100.0, 0.0, 420.0, 511.0)
    ov = draw_ground_truth(None, gt, det)
    red = np.all(ov == RED, axis=2)
    x = round(100 + 320 * 200 / 511)
    assert red[200, x - 3:x + 4].sum() >= 2                          # the line, 2 px thick
    assert red[30:40, 6:200].sum() > 20                              # its caption below the GT's
    assert not red[50:, :90].any() and not red[200, x + 5:].any()
    # an invalid detection draws nothing
    bad = RowDetection.invalid()
    assert not np.all(draw_ground_truth(None, gt, bad) == RED, axis=2).any()
    # the mask tint: half the image, half (255, 80, 0), where the mask is set
    img = np.full((256, 256), 100, np.uint8)                         # grey, half size
    mask = np.zeros((128, 128), np.uint8)
    mask[100:, :10] = 1
    ov = draw_ground_truth(img, gt, mask=mask)
    assert ov.shape == (512, 512, 3)
    assert tuple(ov[500, 5]) == (177, 90, 50)                        # 0.5 * 100 + 0.5 * c
    assert tuple(ov[10, 500]) == (100, 100, 100)                     # untouched, no tint
    assert img[0, 0] == 100 and img.shape == (256, 256)              # the input is not drawn on


def test_binarize_label_thresholds_strictly_and_keeps_tiny_labels():
    # 0-255 labels: above the threshold (127) only; JPEG grey at exactly 127 is background
    lab = np.array([[0, 127], [128, 255]], np.uint8)
    m = binarize_label(lab)
    assert m.shape == (512, 512) and m.dtype == np.uint8 and set(np.unique(m)) == {0, 1}
    assert m[0, 0] == 0 and m[0, 511] == 0 and m[511, 0] == 1 and m[511, 511] == 1
    # 0/1 float labels at 0.5, a label of 2s is a 0-255 one (2 <= 127: background)
    assert binarize_label(np.array([[0.0, 1.0]], np.float32))[0, 511] == 1
    assert not binarize_label(np.full((4, 4), 2, np.uint8)).any()
    # one pixel is a label (nearest-neighbour upscaling), an empty array is not
    assert binarize_label(np.array([[255]], np.uint8)).all()
    with pytest.raises(LabelError, match=r"non-empty HxW .* got shape \(0, 3\)"):
        binarize_label(np.zeros((0, 3), np.uint8))
    with pytest.raises(LabelError, match="got shape"):
        binarize_label(np.zeros(5, np.uint8))
