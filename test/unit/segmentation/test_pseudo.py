"""Pseudo-labels for self-training: clean rows are kept and extended, doubtful predictions dropped."""

import cv2
import numpy as np

from croprow_ros1.segmentation.pseudo import PseudoLabelParams, pseudo_label


def rows(y_top=60, gap=None, shift=0.0):
    m = np.zeros((512, 512), np.float32)
    for b in (56, 256, 456):
        x_top = 256 + (b - 256) * 0.3 + shift
        y0 = y_top
        if gap is not None and b == 256:  # the central row only predicted in its lower part
            y0 = gap
        x0 = x_top + (b + shift - x_top) * (y0 - y_top) / (511 - y_top)
        cv2.line(m, (round(x0), y0), (round(b + shift), 511), 1.0, 6)
    return cv2.GaussianBlur(m, (0, 0), 1.0)


def test_clean_prediction_becomes_full_rows():
    prob = rows(gap=300)
    label, why = pseudo_label(prob, prob.copy(), PseudoLabelParams())
    assert why == "ok" and label.dtype == np.uint8 and label.shape == (512, 512)
    # the central row's fragment (y >= 300) is extended up to where the other rows start
    assert label[100, 240:272].max() == 255
    assert label[:50].max() == 0


def test_flip_disagreement_is_dropped():
    label, why = pseudo_label(rows(), rows(shift=30.0), PseudoLabelParams())
    assert label is None and why == "flip disagreement"


def test_empty_prediction_is_dropped():
    z = np.zeros((512, 512), np.float32)
    assert pseudo_label(z, z, PseudoLabelParams())[0] is None


def test_low_confidence_scan_is_dropped():
    # rows only in the bottom 112 px: no anchor band holds a row, the scan falls back to the
    # paper's fixed anchor and its confidence (0.42) is below min_confidence (0.5)
    prob = rows(y_top=400)
    label, why = pseudo_label(prob, prob.copy(), PseudoLabelParams())
    assert label is None and why == "low confidence"
    label, why = pseudo_label(prob, prob.copy(), PseudoLabelParams(min_confidence=0.4))
    assert why != "low confidence"


def test_mask_not_explained_by_lines_is_dropped():
    prob = rows()
    rng = np.random.default_rng(0)
    ys, xs = rng.integers(0, 512, (2, 6000))
    prob[ys, xs] = 1.0            # speckle the straight lines do not explain
    label, why = pseudo_label(prob, prob.copy(), PseudoLabelParams())
    assert label is None and why == "mask not explained by straight lines"
    label, why = pseudo_label(prob, prob.copy(), PseudoLabelParams(min_explained=0.3))
    assert label is not None and why == "ok"
