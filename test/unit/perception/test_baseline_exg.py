"""ExG baseline (Ahmadi et al.) on the CRDLD fixture images."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from croprow_ros1.evaluation.ground_truth import central_row_from_label, load_label
from croprow_ros1.evaluation.metric import row_errors
from croprow_ros1.perception.baseline_exg import ExGParams, detect_exg, exg_mask, plant_centres
from croprow_ros1.perception.detection import RowDetection

FIX = Path(__file__).resolve().parents[2] / "fixtures" / "crdld"
STEMS = sorted(p.stem for p in (FIX / "image").glob("*.jpg"))


def test_fixture_images_close_to_ground_truth():
    close = 0
    for stem in STEMS:
        img = cv2.imread(str(FIX / "image" / f"{stem}.jpg"))
        det, dbg = detect_exg(img, return_debug=True)
        assert isinstance(det, RowDetection) and det.valid
        assert dbg.mask.shape == (512, 512) and 0 < dbg.mask.mean() < 0.6
        assert 0.0 <= det.confidence <= 1.0
        assert det.anchor_y == 0.0 and det.bottom_y == 511.0
        gt = central_row_from_label(load_label(FIX / "label" / f"{stem}.jpg"))
        dth, dp = row_errors(det, gt)
        close += dth < 30.0 and dp < 60.0
    assert len(STEMS) == 8
    assert close >= 6


def test_no_vegetation_is_invalid():
    grey = np.full((480, 640, 3), 120, np.uint8)
    det = detect_exg(grey)
    assert not det.valid


def test_synthetic_green_rows():
    img = np.full((512, 512, 3), (60, 80, 110), np.uint8)  # brown soil (BGR)
    for bx in (56, 256, 456):
        for y in range(20, 512, 24):  # plants along rows converging to (256, -100)
            x = 256 + (bx - 256) * (y + 100) / 611
            cv2.circle(img, (int(x), y), 6, (40, 170, 40), -1)
    det = detect_exg(img)
    assert det.valid
    assert det.bottom_x == pytest.approx(256, abs=6)
    assert abs(det.heading_error_deg) < 3.0
    centres = plant_centres(exg_mask(img))
    assert len(centres) >= 3 * 15


def test_raw_exg_option_and_bad_input():
    img = cv2.imread(str(FIX / "image" / f"{STEMS[0]}.jpg"))
    assert detect_exg(img, ExGParams(chromatic=False)).valid
    with pytest.raises(ValueError):
        detect_exg(np.zeros((10, 10), np.uint8))
    with pytest.raises(ValueError):
        detect_exg(np.zeros((0, 0, 3), np.uint8))


def test_exg_never_offers_a_row_far_outside_the_image():
    """Regression (found by the node-core fuzz): a faint regular pattern on a tiny dark frame
    fitted a near-horizontal line whose top lay at x = 1431 in scan space, reported valid."""
    data = np.zeros(35 * 69, np.uint8)
    data[61::64] = 1
    img = data.reshape(35, 69).reshape(35, 23, 3)
    det = detect_exg(img)
    if det.valid:
        assert -256.0 <= det.anchor_x <= 768.0 and -256.0 <= det.bottom_x <= 768.0
