"""The triangle scan's parts where survivors of the mutation run of bc5d502's scan.py
(docs/testing.md, fifth and sixth pass) found no test: the refit of a row at the image's sides, of
a one-pixel row and of a tilted row, at exactly an eighth of the rows; the line contrast of a
given line against its definition (candidates of the triangle ROI, a quarter height for full
confidence, never negative), the support term as a factor on it, for lines through the image's
corners; and the line scan's candidates, which end at the triangle's edge.

Oracles are written out here (a per-row loop), not taken from scan.py."""

import math

import numpy as np
import pytest

from croprow_ros1.perception import scan as sc
from croprow_ros1.perception.scan import ScanParams

H = sc.SCAN_SIZE


def line_xs(top, bottom):
    """x of the segment (top, 0) -> (bottom, H-1) on each image row, rounded half up."""
    ys = np.arange(H)
    return top + np.floor((bottom - top) * ys / (H - 1) + 0.5).astype(int)


def line_sum(m, top, bottom):
    """The mask summed along the segment, one sample per image row (clipped to the image)."""
    return float(m[np.arange(H), np.clip(line_xs(top, bottom), 0, H - 1)].sum())


def contrast_oracle(m, top, bottom):
    """Line contrast of the definition: the line's sum minus the median sum of the triangle ROI's
    candidate lines from the same top (Eq. 4), over a quarter of the image height, in [0, 1]."""
    b = 0.4 * H if top <= 0.6 * H else top - 0.2 * H
    c = 0.9 * H if top >= 0.7 * H else top + 0.2 * H
    lo = math.ceil(b)
    hi = max(lo, min(math.floor(c), H - 1))
    median = float(np.median([line_sum(m, top, x) for x in range(lo, hi + 1)]))
    return min(1.0, max(0.0, (line_sum(m, top, bottom) - median) / (H / 4.0)))


def textured_mask(top, bottom, seed, row=0.15):
    """Random background in [0, 0.3) and a one-pixel line (top, 0) -> (bottom, H-1) raised by
    ``row``: every line sum differs, the line's contrast is well inside (0, 1)."""
    rng = np.random.default_rng(seed)
    m = (0.3 * rng.random((H, H))).astype(np.float32)
    m[np.arange(H), np.clip(line_xs(top, bottom), 0, H - 1)] += row
    return m


# ---- the refit at the image's sides ------------------------------------------------------------
def test_the_refit_of_a_row_on_the_left_side_uses_column_0_and_nothing_beyond():
    """A row running down the image's left side (column 0 full, column 1 a quarter): its pixels'
    centre is x = 0.25 / 1.25 = 0.2 on every row. Columns beyond the side hold nothing (they are
    no copies of column 0), and column 0 is the image's."""
    m = np.zeros((H, H), np.float32)
    m[:, 0], m[:, 1] = 1.0, 0.25
    got = sc._refine(m, 0.0, 0.0, 3.0)
    assert got is not None
    assert got == pytest.approx((0.2, 0.2), abs=1e-6)
    got = sc._refine(m, 1.0, 2.0, 3.0)                      # started beside it: the same fit
    assert got == pytest.approx((0.2, 0.2), abs=1e-6)


def test_the_refit_of_a_row_on_the_right_side_uses_column_511_and_nothing_beyond():
    """Mirrored: column 511 full, 510 a quarter: x = 511 - 0.2. The band reaches past the
    image's last column on every row, the last image row included (no wrap, no index error)."""
    m = np.zeros((H, H), np.float32)
    m[:, H - 1], m[:, H - 2] = 1.0, 0.25
    got = sc._refine(m, H - 1.0, H - 1.0, 3.0)
    assert got is not None
    assert got == pytest.approx((H - 1.2, H - 1.2), abs=1e-6)
    got = sc._refine(m, H - 2.0, H - 1.0, 3.5)
    assert got == pytest.approx((H - 1.2, H - 1.2), abs=1e-6)


def test_the_refit_of_a_row_leaving_the_image_through_its_side():
    """A tilted two-pixel row that leaves the image at the right on the lower rows: it is fitted
    on the rows that show it, the columns beyond the side adding nothing."""
    m = np.zeros((H, H), np.float32)
    xs = line_xs(400, 560)                                  # leaves the image near y = 355
    for y, x in enumerate(xs):
        for c in (x, x + 1):
            if 0 <= c < H:
                m[y, c] = 1.0
    top, bottom = sc._refine(m, 398.0, 558.0, 3.0)
    # the rows inside the image (both pixels in view) centre on x + 0.5
    assert top == pytest.approx(400.5, abs=0.3)
    assert bottom == pytest.approx(560.5, abs=0.6)


# ---- the refit of thin and tilted rows -----------------------------------------------------------
@pytest.mark.parametrize("top,bottom", [(100, 420), (420, 120), (250, 262)])
def test_the_refit_finds_a_one_pixel_row_exactly(top, bottom):
    """A one-pixel 0/1 row (each image row weighs 1) started 2 px off: the fit is the drawn line
    to the rasterisation's rounding (the bottom of a tilted row, a * (H - 1) + b, included)."""
    m = np.zeros((H, H), np.float32)
    m[np.arange(H), line_xs(top, bottom)] = 1.0
    got = sc._refine(m, top + 2.0, bottom - 2.0, 3.0)
    assert got is not None
    assert got[0] == pytest.approx(top, abs=0.15)
    assert got[1] == pytest.approx(bottom, abs=0.15)
    # a probability row of 0.6 fits the same line
    got = sc._refine(0.6 * m, top + 2.0, bottom - 2.0, 3.0)
    assert got == pytest.approx((top, bottom), abs=0.15)


def test_the_refit_needs_exactly_an_eighth_of_the_rows():
    """At least H / 8 = 64 image rows must show the row near the line: 64 fit, 63 do not."""
    for rows, fits in ((H // 8, True), (H // 8 - 1, False)):
        m = np.zeros((H, H), np.float32)
        ys = np.arange(rows)
        m[ys, line_xs(250, 290)[:rows]] = 1.0
        got = sc._refine(m, 250.0, 290.0, 3.0)
        assert (got is not None) is fits, rows
        if fits:   # fitted on the top eighth: the bottom is extrapolated 8-fold
            assert got[0] == pytest.approx(250.0, abs=0.3)
            assert got[1] == pytest.approx(290.0, abs=2.0)


# ---- the line contrast and the confidence of a given line ---------------------------------------
@pytest.mark.parametrize("top,bottom", [
    (256, 280), (150, 330), (0, 100), (0, 0), (511, 511), (511, 430), (380, 511), (20, 0),
])
def test_the_line_contrast_is_its_definition(top, bottom):
    """line_confidences' contrast (full_support 0: also the confidence) equals the definition,
    for lines inside the triangle and lines to or from the image's corners."""
    m = textured_mask(top, bottom, seed=top * 1000 + bottom)
    want = contrast_oracle(m, top, bottom)
    assert 0.05 < want < 0.95                              # the test's mask: unsaturated
    contrast, conf = sc.line_confidences(m, float(top), float(bottom), 0, ScanParams(full_support=0.0))
    assert contrast == pytest.approx(want, abs=1e-5)
    assert conf == contrast
    # a line's ends are read at the nearest pixel
    contrast, _ = sc.line_confidences(m, top + 0.3, bottom - 0.3, 0, ScanParams(full_support=0.0))
    assert contrast == pytest.approx(want, abs=1e-5)


def test_a_line_weaker_than_its_candidates_has_zero_contrast_not_a_negative_one():
    """A line through nothing while the triangle's candidates cross a wide patch of row pixels:
    the sum is below the candidates' median; the contrast (and the confidence) is 0."""
    m = np.zeros((H, H), np.float32)
    m[H // 2:, 200:320] = 1.0
    assert line_sum(m, 256, 100) < 100 < np.median([line_sum(m, 256, x) for x in range(205, 308)])
    for full_support in (0.0, 0.5):
        contrast, conf = sc.line_confidences(m, 256.0, 100.0, 0, ScanParams(full_support=full_support))
        assert (contrast, conf) == (0.0, 0.0)


def test_the_confidence_is_the_unsaturated_contrast_times_the_support_term():
    """A 0/1 row solid on 100 rows: contrast 100 / (H / 4) = 0.78 (no saturation), support
    100 / H of the rows: confidence = contrast * (100 / H) / full_support."""
    m = np.zeros((H, H), np.float32)
    ys = np.arange(150, 250)
    m[ys, line_xs(256, 280)[150:250]] = 1.0
    for full_support in (0.5, 0.25):
        contrast, conf = sc.line_confidences(m, 256.0, 280.0, 0, ScanParams(full_support=full_support))
        assert contrast == pytest.approx(100 / (H / 4.0), abs=1e-6)
        support = 100 / H
        assert conf == pytest.approx(contrast * min(1.0, support / full_support), rel=1e-6)
    # a support above full_support caps the factor at 1: the confidence is the contrast
    contrast, conf = sc.line_confidences(m, 256.0, 280.0, 0, ScanParams(full_support=0.1))
    assert conf == pytest.approx(contrast, rel=1e-9)


# ---- the line scan's candidates -------------------------------------------------------------------
@pytest.mark.parametrize("anchor", [256.0, 150.0, 330.0])
def test_the_line_scan_ends_at_the_triangles_edge(anchor):
    """A row whose bottom lies one pixel beyond the triangle's right edge C: the scan's best
    bottom is C itself (the candidate next to it), its contrast is the definition's over
    [B, C]."""
    _, hi = sc.candidate_range(anchor)
    a = int(anchor)
    m = textured_mask(a, hi + 1, seed=a, row=0.3)
    got_anchor, bottom, score, conf = sc._line_scan(m, anchor)
    assert got_anchor == anchor
    assert bottom == float(hi)
    assert score == pytest.approx(line_sum(m, a, hi), rel=1e-5)
    assert conf == pytest.approx(contrast_oracle(m, a, hi), abs=1e-5)


# ---- mask preparation: the contract "a 512x512 float32 mask in [0, 1]" -------------------------
def test_a_prepared_mask_is_returned_as_it_is_not_copied():
    """float32, 512x512, C-contiguous and within [0, 1], its bounds 0 and 1 included: the same
    array comes back (the scan only reads it)."""
    m = np.zeros((H, H), np.float32)
    m[5, 5], m[6, 6] = 1.0, 0.5
    assert sc.prepare_mask(m) is m
    half = np.full((H, H), 0.5, np.float32)              # neither bound reached
    assert sc.prepare_mask(half) is half
    ones = np.ones((H, H), np.float32)
    assert sc.prepare_mask(ones) is ones


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("peak,scale", [
    (1.0, 1.0),               # probabilities: as they are, 1 included
    (1.5, 1 / 255.0),         # any peak above 1: a 0-255 mask
    (255.0, 1 / 255.0),       # 255 included
    (256.0, 1 / 65535.0),     # above 255: a 16-bit mask
])
def test_a_float_mask_is_scaled_by_its_peak(dtype, peak, scale):
    m = np.zeros((H, H), dtype)
    m[5, 5], m[6, 6] = peak, 0.5 * peak
    got = sc.prepare_mask(m)
    assert got.dtype == np.float32 and got.max() <= 1.0
    assert got[5, 5] == pytest.approx(peak * scale, rel=1e-6)
    assert got[6, 6] == pytest.approx(0.5 * peak * scale, rel=1e-6)


def test_an_infinite_pixel_does_not_scale_the_others():
    m = np.zeros((H, H), np.float32)
    m[5, 5], m[6, 6], m[7, 7] = 0.6, np.inf, -np.inf
    got = sc.prepare_mask(m)
    assert (got[5, 5], got[6, 6], got[7, 7]) == (pytest.approx(0.6), 1.0, 0.0)


def test_any_integer_mask_comes_out_in_0_1():
    """Signed masks clamp their negatives to 0; beyond 16 bits, values saturate at 1."""
    m = np.zeros((H, H), np.int16)
    m[5, 5], m[6, 6] = -7, 255
    got = sc.prepare_mask(m)
    assert (got[5, 5], got[6, 6], got.min(), got.max()) == (0.0, 1.0, 0.0, 1.0)
    m = np.zeros((H, H), np.int32)
    m[5, 5], m[6, 6] = 100000, 65535
    got = sc.prepare_mask(m)
    assert (got[5, 5], got[6, 6], got.max()) == (1.0, 1.0, 1.0)


def test_a_single_channel_mask_is_the_plain_mask():
    """HxWx1 is read as HxW: an integer one is resized by nearest neighbour as well."""
    small = np.zeros((256, 256), np.uint8)
    small[10, 10] = 1
    small[100:, 50:60] = 1
    want = sc.prepare_mask(small)
    got = sc.prepare_mask(small[:, :, None])
    assert set(np.unique(got)) == {0.0, 1.0}
    np.testing.assert_array_equal(got, want)


def test_the_empty_mask_error_says_so():
    with pytest.raises(ValueError, match=r"^mask is empty$"):
        sc.prepare_mask(np.zeros((0, 5), np.float32))


# ---- the support term's window -----------------------------------------------------------------
def thin_row(top, bottom, x_shift=0):
    m = np.zeros((H, H), np.float32)
    m[np.arange(H), np.clip(line_xs(top, bottom) + x_shift, 0, H - 1)] = 1.0
    return m


@pytest.mark.parametrize("top,bottom", [(50, 460), (460, 50), (256, 256)])
def test_the_support_window_reaches_3_px_on_both_sides_of_a_steep_line(top, bottom):
    """A one-pixel row seen from lines 3 px to either side: every row counts (the window is
    [-3, +3] around the line's rounded x, on every image row of a steep line); 4 px: none."""
    m = thin_row(top, bottom)
    for d in (-3, 3):
        assert sc.row_support(m, top + d, bottom + d) == 1.0, d
    for d in (-4, 4):
        assert sc.row_support(m, top + d, bottom + d) == 0.0, d


def test_the_support_of_one_image_row():
    m = thin_row(250, 260)
    assert sc.row_support(m, 250, 260, 10, 11) == 1.0
    assert sc.row_support(m, 300, 300, 10, 11) == 0.0


def test_the_support_window_at_the_image_sides():
    """Rows in the image's first and last columns are seen from lines over them or just beyond
    the side; columns beyond the side hold nothing (they are not the side column again), on
    every image row, the last included."""
    left = np.zeros((H, H), np.float32)
    left[:, 0] = 1.0
    assert sc.row_support(left, 0.0, 0.0) == 1.0
    assert sc.row_support(left, -3.0, -3.0) == 1.0
    assert sc.row_support(left, -4.0, -4.0) == 0.0
    right = np.zeros((H, H), np.float32)
    right[:, H - 1] = 1.0
    assert sc.row_support(right, H - 1.0, H - 1.0) == 1.0
    assert sc.row_support(right, H + 2.0, H + 2.0) == 1.0
    assert sc.row_support(right, H + 3.0, H + 3.0) == 0.0
    assert sc.row_support(right, H - 2.0, H - 2.0, H - 8) == 1.0      # the bottom rows
    inner = np.zeros((H, H), np.float32)
    inner[:, H - 2] = 1.0                                # the column next to the side
    assert sc.row_support(inner, H + 2.0, H + 2.0) == 0.0


@pytest.mark.parametrize("top,bottom", [(100, 420), (400, 150)])
def test_the_refit_of_a_row_wider_than_its_band_stays_on_the_line_it_started_from(top, bottom):
    """A uniform row 15 px wide and a band of +-3 px centred on its centre line: each row's
    pixels centre on the band's own centre, so the fit is the line it started from, on every
    image row (the band follows x(y) = top + (bottom - top) * y / (H - 1)), passes included."""
    m = np.zeros((H, H), np.float32)
    for y, x in enumerate(line_xs(top, bottom)):
        m[y, x - 7:x + 8] = 1.0
    got = sc._refine(m, float(top), float(bottom), 3.0)
    assert got == pytest.approx((top, bottom), abs=0.4)
