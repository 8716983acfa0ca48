"""The 'mask' detector: the triangle scan on masks handed in (a mask topic, label files, the
simulator's true mask), without a segmenter and without an image path; the overlay draws the mask
the scan read (prepared once, in any of the forms the scan accepts)."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from croprow_ros1.evaluation.ground_truth import binarize_label
from croprow_ros1.perception.detection import RowDetection
from croprow_ros1.perception.overlay import draw_overlay
from croprow_ros1.perception.pipeline import PerceptionConfig, RowPerception, model_description
from croprow_ros1.perception.scan import ScanParams, prepare_mask, triangle_scan

LABELS = Path(__file__).resolve().parents[2] / 'fixtures' / 'crdld' / 'label'


def _label(i: int = 0) -> np.ndarray:
    path = sorted(LABELS.iterdir())[i]
    return binarize_label(cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)).astype(np.float32)


def test_mask_detector_scans_masks_and_refuses_images():
    p = RowPerception(PerceptionConfig(detector='mask', track=None))
    assert p.segmenter is None
    assert model_description(p) == 'triangle scan on masks'
    with pytest.raises(ValueError, match="'mask' detector"):
        p.detect_image(np.zeros((480, 640, 3), np.uint8))
    label = _label()
    det = p.process_mask(label)
    ref = triangle_scan(label, p.config.scan)
    assert det.valid and ref.valid
    assert det.anchor_x == pytest.approx(ref.anchor_x) and det.bottom_x == pytest.approx(ref.bottom_x)


def test_overlay_tints_a_0_255_mask_as_the_scan_reads_it():
    base = np.full((512, 512, 3), 100, np.uint8)
    mask8 = np.zeros((512, 512), np.uint8)
    mask8[300:320, 10:30] = 255
    mask8[300:320, 40:60] = 128
    img = draw_overlay(base, mask8, RowDetection.invalid(), ScanParams())
    ref = draw_overlay(base, prepare_mask(mask8), RowDetection.invalid(), ScanParams())
    assert np.array_equal(img, ref)
    assert tuple(img[310, 20]) == (50, 50, 177)        # 255: full tint
    assert abs(int(img[310, 50, 2]) - 138) <= 1        # 128: about half, not full
    small = cv2.resize(mask8, (256, 256), interpolation=cv2.INTER_NEAREST)
    assert tuple(draw_overlay(base, small, RowDetection.invalid())[310, 20]) == (50, 50, 177)
