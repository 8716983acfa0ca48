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
