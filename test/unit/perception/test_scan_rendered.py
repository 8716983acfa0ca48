"""The scan on rendered simulator frames through the shipped U-Net (the nodes' code path): rows
seen at a large heading are found (wide search), the end of row is read near the row's true end
(row pixels at mask_level, empty bands), and nothing full-height is invented at the row's end."""

import dataclasses
import math

import cv2
import numpy as np
import pytest

from croprow_ros1.perception.pipeline import PerceptionConfig, RowPerception
from croprow_ros1.perception.scan import SHIFTS_ALL_FAILED, ScanParams, triangle_scan
from croprow_ros1.sim.field import Field
from croprow_ros1.sim.render import Camera, Renderer
from croprow_ros1.sim.scenario import load_scenario, scenario_from_dict


@pytest.fixture(scope="module")
def world():
    sc = load_scenario(None)  # the default field: straight 6 m sugar-beet rows
    fld = Field(sc.field, seed=4)
    return fld, Renderer(fld, Camera(sc.camera), seed=4)


@pytest.fixture(scope="module")
def unet():
    return RowPerception(PerceptionConfig(detector="unet", threads=1))


def _frame(world, unet, lateral, heading_deg, along):
    fld, ren = world
    pose = fld.start_pose(lateral, math.radians(heading_deg), along)
    img = ren.render(pose)
    return unet.segmenter(img), ren.label(pose), ren.true_row(pose)


@pytest.mark.parametrize("lateral, heading_deg", [(0.005, 18.0), (-0.07, 19.5), (-0.17, -10.5)])
def test_row_seen_at_a_large_heading_is_found(world, unet, lateral, heading_deg):
    """Starts of the servo experiment (+-20 deg): the row's ends lie more than 0.2 W apart, which
    the triangle ROI cannot hold; the wide search finds the true central row, in the U-Net's
    mask and in the true label alike."""
    mask, label, gt = _frame(world, unet, lateral, heading_deg, 0.0)
    scan = unet.config.scan
    assert scan.wide_search  # the nodes' and the simulator's default
    # Bottom tolerance: 3 px on the true label (exact lines); 16 px on the U-Net's mask, whose
    # line follows the plants in view. The plants scatter about their row's centre line (sim
    # Field: lateral sd 0.02 m, about 7 px at the image's bottom here); at (-17 cm, -10.5 deg)
    # the plants of the lower half lie 7-14 px left of the centre line (green-pixel centroids
    # per 64-row band: -8, -14, -9, -7 px), the mask follows them (its centroids -5 to -14 px)
    # and the scan the mask (within 2 px), so the row's bottom reads 13.8 px off the centre
    # line with the shipped model (release 1, whose lines were straighter: 6.9 px). A neighbour
    # row lies > 100 px away at the bottom, so 16 px still tells the central row from any other.
    for m, bottom_tol in ((mask, 16.0), (label, 3.0)):
        det = triangle_scan(m, scan)
        assert det.valid and det.shifts == 0 and det.confidence > 0.5
        assert abs(det.heading_error_deg - gt.heading_error_deg) < 2.0
        assert abs(det.bottom_x - gt.bottom_x) < bottom_tol
        paper = triangle_scan(m, dataclasses.replace(scan, wide_search=False, anchor_peaks=1))
        assert not (paper.valid and abs(paper.bottom_x - gt.bottom_x) < 12.0
                    and abs(paper.heading_error_deg - gt.heading_error_deg) < 2.0)


@pytest.mark.parametrize("along", [4.6, 4.8, 5.2])
def test_no_full_height_row_at_the_row_end(world, unet, along):
    """The rows end in view: the wide search must not turn their lower part into a full row."""
    mask, label, _ = _frame(world, unet, 0.0, 0.0, along)
    for m in (mask, label):
        det = triangle_scan(m, unet.config.scan)
        assert det.shifts == SHIFTS_ALL_FAILED and not det.valid


def test_end_of_row_is_read_near_the_true_end(world, unet):
    """Approaching the row's end (4.0-4.4 m of the 6 m rows): the end of row that the nodes' scan
    reads (row pixels at mask_level, the EOR band above the shifted anchor band) lies near the
    true end: on average less than 50 px ahead of it, never more than 80 px ahead, never more
    than 20 px behind (a late end of row makes the exit late, an early one stops the robot in
    the row). The shipped model: 14, 34, 55, -9, 2 px (mean 19); release 1, whose probabilities
    faded out beyond the row's end, read 116, 65, 67, 78, 104 px (mean 86) and fails this. (The
    earlier version of this test also required the raw probabilities, mask_level 0, to read the
    end 50+ px further ahead still: true of release 1 only; the shipped model's probabilities
    stop at the row's end, raw reads 14, 34, 55, -6, 6 px, so mask_level no longer changes it.)"""
    level = unet.config.scan
    assert level.mask_level > 0  # the nodes' scan counts row pixels
    err = []
    for along in np.arange(4.0, 4.45, 0.1):
        mask, label, _ = _frame(world, unet, 0.0, 0.0, float(along))
        true_end = int(np.flatnonzero(label.sum(axis=1) > 0)[0])
        a = triangle_scan(mask, level)
        assert a.shifts >= 1, along  # the row's end is in view: the anchor band shifted
        err.append(true_end - a.eor_raw)
    assert np.mean(err) < 50 and max(err) < 80 and min(err) > -20, err


def test_empty_end_of_row_band_reads_its_bottom():
    """No row pixel in the EOR band: the row ends below it, so the band's bottom row is the end
    of row (it was the band's top, which read as an end far ahead and kept the filter out of
    the exit band)."""
    from croprow_ros1.evaluation.synthetic import draw_rows

    m = draw_rows(256, 250, 190, -250, y_end=330)  # every anchor band is empty
    det = triangle_scan(m, ScanParams())
    assert det.shifts == SHIFTS_ALL_FAILED and det.eor_raw == 306.0
    empty = triangle_scan(np.zeros((512, 512), np.float32), ScanParams())
    assert empty.eor_raw == 306.0 and not empty.valid


def test_anchor_by_row_pixels_near_the_row_end(unet):
    """Near the row's end (seed 3, 4.12 m) the anchor band's strongest column of probabilities is
    a neighbour row's faded edge at the band's border, whose triangle holds one candidate: no
    row, and the robot stopped. Counted as row pixels (mask_level), the central row wins."""
    sc = load_scenario(None)
    fld = Field(sc.field, seed=3)
    ren = Renderer(fld, Camera(sc.camera), seed=3)
    pose = fld.start_pose(0.008, math.radians(-0.93), 4.12)
    mask, gt = unet.segmenter(ren.render(pose)), ren.true_row(pose)
    det = triangle_scan(mask, unet.config.scan)
    assert det.valid and det.shifts == 2
    assert abs(det.bottom_x - gt.bottom_x) < 8 and abs(det.heading_error_deg - gt.heading_error_deg) < 1.5


@pytest.mark.parametrize("widen_px", [1, 2])
def test_row_at_a_large_heading_beats_a_shifted_band_row(unet, widen_px):
    """Exit experiment seed 105, start +5.5 cm / +19.7 deg (never acquired when the scan's own row
    from a shifted band kept its place): the tilted central row leaves the top band's anchor
    columns, and a lower band holds an anchor whose line cuts across the rows (bottom nearer W/2
    than the true row's); that is no full-height row, so the wide search's row (the true central
    one) is taken. Release 1's mask held that shifted-band anchor by itself (its rows were
    wider); the shipped model's thinner rows hold none (the paper's scan: no row, shifts 3), so
    the situation is built from the same mask with its rows widened by ``widen_px`` on each side
    (a grey dilation): the scan without the wide search must then read the shifted-band row (the
    precondition that makes this test able to fail), the nodes' scan the true row, on the
    widened and on the unchanged mask."""
    sc = load_scenario(None)
    fld = Field(sc.field, seed=105)
    ren = Renderer(fld, Camera(sc.camera), seed=105)
    pose = fld.start_pose(0.0553, math.radians(19.66), 0.0)
    mask, gt = unet.segmenter(ren.render(pose)), ren.true_row(pose)
    wide_mask = cv2.dilate(mask, np.ones((1, 2 * widen_px + 1), np.uint8))
    scan = unet.config.scan
    paper = triangle_scan(wide_mask, dataclasses.replace(scan, wide_search=False))
    assert paper.valid and paper.shifts >= 1 and abs(paper.bottom_x - 256) < abs(gt.bottom_x - 256)
    for m in (wide_mask, mask):
        det = triangle_scan(m, scan)
        assert det.valid and det.shifts == 0 and det.confidence > 0.5
        assert abs(det.heading_error_deg - gt.heading_error_deg) < 2.0
        assert abs(det.bottom_x - gt.bottom_x) < 12.0


@pytest.mark.parametrize("seed, lateral, heading_deg", [(10100, -1.021, -3.898),
                                                        (10103, -0.021, -3.9),
                                                        (10103, -0.05, -5.0)])
def test_central_row_of_a_bent_field_is_no_neighbour(unet, seed, lateral, heading_deg):
    """A field bent right (R -30 m) at a row's start: the paper's argmax anchor takes the right
    neighbour, whose column in the top band holds more row pixels than the bent central row's
    (seed 10100: 58.6 against 51.8; line score 196 against 368), and in `sim-eval field` the
    robot acquired it and drove across a row (4 wheel crossings). The nodes' scan
    (anchor_peaks 2) tries the band's second peak and keeps the central row."""
    sc = scenario_from_dict({"field": {"curvature_radius": -30.0, "row_length": 8.0,
                                       "gap_fraction": 0.1}})
    fld = Field(sc.field, seed=seed)
    ren = Renderer(fld, Camera(sc.camera), seed=seed)
    pose = fld.start_pose(lateral, math.radians(heading_deg), 0.0)
    mask, gt = unet.segmenter(ren.render(pose)), ren.true_row(pose)
    scan = unet.config.scan
    assert scan.anchor_peaks == 2  # the nodes' and the simulator's default
    det = triangle_scan(mask, scan)
    assert det.valid and det.confidence > 0.5
    assert abs(det.bottom_x - gt.bottom_x) < 16.0  # a neighbour lies > 150 px away
    paper = triangle_scan(mask, dataclasses.replace(scan, anchor_peaks=1))
    assert paper.valid and abs(paper.bottom_x - gt.bottom_x) > 150.0
