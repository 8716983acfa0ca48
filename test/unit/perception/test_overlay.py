"""The debug overlay draws what the scan saw and found, each at its place and in its colour."""

import numpy as np

from croprow_ros1.perception.detection import RowDetection
from croprow_ros1.perception.overlay import draw_overlay
from croprow_ros1.perception.scan import ScanParams, candidate_range

BLUE_ROI, YELLOW_TRI, GREEN, ORANGE, MAGENTA = (255, 128, 0), (0, 255, 255), (0, 255, 0), \
    (0, 128, 255), (255, 0, 255)


def _det(**kw):
    det = RowDetection.from_points(200.0, 0.0, 300.0, 511.0, confidence=0.9, **kw)
    return det


def test_row_rois_and_eor_lines_are_drawn_where_they_are():
    det = _det(shifts=1, eor_raw=90.0)
    det.eor_filtered = 140.0
    img = draw_overlay(np.zeros((512, 512, 3), np.uint8), None, det, ScanParams())
    # detected row A -> P_r (green, 3 px): its midpoint and a point at a quarter
    assert tuple(img[255, 250]) == GREEN and tuple(img[128, 225]) == GREEN
    assert tuple(img[255, 200]) != GREEN               # not elsewhere on that image row
    # anchor ROI of band n = 1 (blue): x in [0.2W, 0.7W] = [102, 358], y in [h, 2h] = [102, 204]
    assert tuple(img[102, 150]) == BLUE_ROI and tuple(img[204, 150]) == BLUE_ROI
    assert tuple(img[150, 102]) == BLUE_ROI and tuple(img[150, 358]) == BLUE_ROI
    assert tuple(img[50, 150]) != BLUE_ROI             # band 0 is not drawn
    # triangle ROI (yellow): the bottom-edge candidates [B, C] of the anchor
    lo, hi = candidate_range(200.0)
    assert tuple(img[511, (lo + hi) // 2]) == YELLOW_TRI or tuple(img[510, (lo + hi) // 2]) \
        == YELLOW_TRI
    # raw EOR (orange) and filtered EOR (green) lines across the image
    assert tuple(img[90, 5]) == ORANGE and tuple(img[90, 500]) == ORANGE
    assert tuple(img[140, 5]) == GREEN and tuple(img[140, 500]) == GREEN
    assert tuple(img[4, 200]) == MAGENTA               # the anchor point
    assert img[470:512, 8:200].max() == 255            # the theta/dP text


def test_mask_is_tinted_red_in_proportion():
    mask = np.zeros((512, 512), np.float32)
    mask[300:320, 10:30] = 1.0
    mask[300:320, 40:60] = 0.5
    base = np.full((512, 512, 3), 100, np.uint8)
    img = draw_overlay(base, mask, RowDetection.invalid(), ScanParams())
    assert tuple(img[310, 20]) == (50, 50, 177)        # full: half image, half red
    assert tuple(img[310, 50]) == (75, 75, 138)        # half probability: a quarter red
    assert tuple(img[310, 80]) == (100, 100, 100)      # no mask: untouched


def test_invalid_row_draws_no_row_but_says_so():
    img = draw_overlay(np.zeros((512, 512, 3), np.uint8), None,
                       RowDetection.invalid(shifts=3), ScanParams())
    assert not (img == np.array(GREEN, np.uint8)).all(axis=2).any()
    assert not (img == np.array(YELLOW_TRI, np.uint8)).all(axis=2).any()
    # band min(3, n_max = 2) is framed: y in [2h, 3h] = [204, 306]
    assert tuple(img[204, 150]) == BLUE_ROI and tuple(img[306, 150]) == BLUE_ROI
