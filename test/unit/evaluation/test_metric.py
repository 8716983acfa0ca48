"""Epsilon score and error statistics on hand-computed cases."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from croprow_ros1.evaluation.metric import eps, row_errors, summarize
from croprow_ros1.perception.detection import RowDetection

nan = math.nan


def test_row_errors_valid_and_invalid():
    gt = SimpleNamespace(heading_error_deg=2.0, bottom_x=260.0)
    det = RowDetection.from_points(250.0, 0.0, 250.0, 511.0)  # vertical, bottom x 250
    dth, dp = row_errors(det, gt)
    assert dth == pytest.approx(2.0)
    assert dp == pytest.approx(10.0)
    assert all(math.isnan(v) for v in row_errors(RowDetection.invalid(), gt))
    assert all(math.isnan(v) for v in row_errors(None, gt))
    broken = RowDetection.from_points(250.0, 0.0, 250.0, 511.0)
    broken.bottom_x = math.inf
    assert all(math.isnan(v) for v in row_errors(broken, gt))


def test_row_errors_sign_convention():
    # bottom end right of top end: positive theta; errors are absolute
    det = RowDetection.from_points(200.0, 0.0, 711.0, 511.0)  # 45 deg
    gt = SimpleNamespace(heading_error_deg=-45.0, bottom_x=711.0)
    dth, dp = row_errors(det, gt)
    assert dth == pytest.approx(90.0)
    assert dp == pytest.approx(0.0)


def test_eps_hand_computed():
    # 1 - (1/(2*2)) * (1/2 + 10/20 + 2/2 + 20/20) = 1 - 3/4
    assert eps([1, 2], [10, 20], 2, 20) == pytest.approx(0.25)
    # fixed bounds: 1 - (9/90 + 51.2/512 + 0 + 0) / 4 = 0.95
    assert eps([9, 0], [51.2, 0], 90, 512) == pytest.approx(0.95)
    # a failure counts as the bound: 1 - (0 + 0 + 1 + 1) / 4 = 0.5
    assert eps([0, nan], [0, nan], 90, 512) == pytest.approx(0.5)
    # errors above a fixed bound are clipped to it
    assert eps([180], [1024], 90, 512) == pytest.approx(0.0)
    assert math.isnan(eps([], [], 1, 1))
    with pytest.raises(ValueError):
        eps([1, 2], [1], 1, 1)


def test_summarize_with_failure():
    s = summarize([1.0, 2.0, nan], [10.0, 20.0, nan])
    assert s["n"] == 3 and s["n_failures"] == 1
    assert s["failures"] == pytest.approx(1 / 3)
    # paper bounds = largest finite errors (2 deg, 20 px); failure scores 1+1
    # terms: (0.5+0.5) + (1+1) + (1+1) = 5 -> 1 - 5/6
    assert s["theta_max_used"] == 2.0 and s["p_max_used"] == 20.0
    assert s["eps_paper"] == pytest.approx(1 - 5 / 6)
    # fixed: (1/90 + 10/512 + 2/90 + 20/512 + 2) / 6
    want = 1 - (3 / 90 + 30 / 512 + 2) / 6
    assert s["eps_fixed"] == pytest.approx(want)
    # raw stats: the failure is scored as the largest possible error (90 deg, 512 px)
    assert s["theta_max"] == 90.0 and s["offset_max"] == 512.0
    assert s["theta_median"] == pytest.approx(2.0)
    assert s["offset_median"] == pytest.approx(20.0)
    assert s["theta_p95"] == pytest.approx(np.percentile([1, 2, 90], 95))


def test_summarize_no_failures_and_degenerate():
    s = summarize([0.0, 0.0], [0.0, 0.0])
    assert s["eps_paper"] == 1.0 and s["eps_fixed"] == 1.0 and s["failures"] == 0.0
    s = summarize([4.0, 2.0], [8.0, 0.0])
    # 1 - (1 + 1 + 0.5 + 0) / 4
    assert s["eps_paper"] == pytest.approx(0.375)
    assert s["theta_max"] == 4.0 and s["offset_max"] == 8.0
    # all images failed: every score 0, never nan or 1
    s = summarize([nan, nan], [nan, nan])
    assert s["eps_paper"] == 0.0 and s["eps_fixed"] == 0.0 and s["failures"] == 1.0
    # zero finite errors plus a failure: the failure still scores 0
    s = summarize([0.0, nan], [0.0, nan])
    assert s["eps_paper"] == pytest.approx(0.5)


def test_row_errors_never_score_a_row_not_marked_valid():
    gt = SimpleNamespace(heading_error_deg=0.0, bottom_x=256.0)
    det = RowDetection.from_points(256.0, 0.0, 256.0, 511.0)  # a perfect line ...
    det.valid = False                                          # ... that the detector refused
    assert all(math.isnan(v) for v in row_errors(det, gt))
    no_flag = SimpleNamespace(heading_error_deg=0.0, bottom_x=256.0)   # a detection without a valid flag
    assert all(math.isnan(v) for v in row_errors(no_flag, gt))


def test_eps_half_failed_sample_is_a_failure():
    # a heading without a bottom point (or the reverse) is no row: both terms at the bound
    assert eps([1.0], [nan], 90, 512) == pytest.approx(0.0)
    assert eps([nan], [1.0], 90, 512) == pytest.approx(0.0)
    s = summarize([1.0, 2.0, 3.0], [10.0, nan, 30.0])
    assert s["n_failures"] == 1 and s["theta_max_used"] == 3.0  # the half sample is not a max


def test_eps_bounds_below_one_and_zero():
    # a sub-pixel bound still normalises: 1 - (0/1 + 0.25/0.5) / 2 = 0.75
    assert eps([0.0], [0.25], 1.0, 0.5) == pytest.approx(0.75)
    # a zero bound makes that term 0: 1 - (0.5 + 0) / 2
    assert eps([1.0], [0.0], 2.0, 0.0) == pytest.approx(0.75)
    assert eps([0.0], [5.0], 0.0, 10.0) == pytest.approx(0.75)
    # negative (signed) errors are clipped to 0, never counted better than perfect
    assert eps([-45.0], [-256.0], 90, 512) == pytest.approx(1.0)


def test_length_mismatch_is_named():
    with pytest.raises(ValueError, match="differ in length"):
        eps([1, 2], [1], 1, 1)
    with pytest.raises(ValueError, match="differ in length"):
        summarize([1, 2], [1])


def test_summarize_small_errors_keep_their_own_bounds():
    # finite maxima below 1 (deg / px) are the paper bounds, also with a failure present
    s = summarize([0.5, 0.25, nan], [0.5, 0.25, nan])
    assert s["theta_max_used"] == 0.5 and s["p_max_used"] == 0.5
    assert s["eps_paper"] == pytest.approx(1 - (2 + 1 + 2) / 6)  # terms (1+1), (.5+.5), failure
    # one image: its statistics are its own errors
    one = summarize([1.5], [7.0])
    assert (one["theta_median"], one["theta_max"], one["offset_median"]) == (1.5, 1.5, 7.0)
    # no failures: raw statistics are the errors themselves (no fill value enters)
    s = summarize([0.5, 0.5], [0.5, 0.5])
    assert s["theta_max"] == 0.5 and s["offset_max"] == 0.5 and s["failures"] == 0.0
    assert math.isnan(summarize([], [])["failures"]) and summarize([], [])["n"] == 0
