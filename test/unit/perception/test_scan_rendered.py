"""The scan on rendered simulator frames through the shipped U-Net (the nodes' code path): rows
seen at a large heading are found (wide search), the end of row is read where the row ends
(row pixels at mask_level, empty bands), and nothing full-height is invented at the row's end."""

import dataclasses
import math

import numpy as np
import pytest

from croprow_ros1.perception.pipeline import PerceptionConfig, RowPerception
from croprow_ros1.perception.scan import SHIFTS_ALL_FAILED, ScanParams, triangle_scan
from croprow_ros1.sim.field import Field
from croprow_ros1.sim.render import Camera, Renderer
from croprow_ros1.sim.scenario import load_scenario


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
    for m in (mask, label):
        det = triangle_scan(m, scan)
        assert det.valid and det.shifts == 0 and det.confidence > 0.5
        assert abs(det.heading_error_deg - gt.heading_error_deg) < 2.0
        assert abs(det.bottom_x - gt.bottom_x) < 12.0
        paper = triangle_scan(m, dataclasses.replace(scan, wide_search=False))
        assert not (paper.valid and abs(paper.bottom_x - gt.bottom_x) < 12.0
                    and abs(paper.heading_error_deg - gt.heading_error_deg) < 2.0)


@pytest.mark.parametrize("along", [4.6, 4.8, 5.2])
def test_no_full_height_row_at_the_row_end(world, unet, along):
    """The rows end in view: the wide search must not turn their lower part into a full row."""
    mask, label, _ = _frame(world, unet, 0.0, 0.0, along)
    for m in (mask, label):
        det = triangle_scan(m, unet.config.scan)
        assert det.shifts == SHIFTS_ALL_FAILED and not det.valid


def test_end_of_row_is_read_from_row_pixels(world, unet):
    """Approaching the row's end: the U-Net's probabilities fade out beyond the end instead of
    stopping there. Counting row pixels (mask_level 0.5) puts the end of row about 60-120 px
    ahead of the true end, never behind it; the raw probabilities read it 50+ px further ahead
    still (the first release's EOR, which made the exit late)."""
    level, raw = unet.config.scan, dataclasses.replace(unet.config.scan, mask_level=0.0)
    err_level, err_raw = [], []
    for along in np.arange(4.0, 4.45, 0.1):
        mask, label, _ = _frame(world, unet, 0.0, 0.0, float(along))
        true_end = int(np.flatnonzero(label.sum(axis=1) > 0)[0])
        a, b = triangle_scan(mask, level), triangle_scan(mask, raw)
        assert a.shifts >= 1 and b.shifts >= 1
        err_level.append(true_end - a.eor_raw)
        err_raw.append(true_end - b.eor_raw)
    assert np.mean(err_level) < 100 and min(err_level) > -20, err_level
    assert np.mean(err_raw) > np.mean(err_level) + 50, (err_raw, err_level)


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


def test_row_at_a_large_heading_beats_a_shifted_band_row(unet):
    """Exit experiment seed 105, start +5.5 cm / +19.7 deg (never acquired when the scan's own row
    from a shifted band kept its place): the tilted central row leaves the top band's anchor
    columns, band 2 holds a weak piece of another line (bottom nearer W/2 than the true row's);
    that is no full-height row, so the wide search's row (the true central one) is taken."""
    sc = load_scenario(None)
    fld = Field(sc.field, seed=105)
    ren = Renderer(fld, Camera(sc.camera), seed=105)
    pose = fld.start_pose(0.0553, math.radians(19.66), 0.0)
    mask, gt = unet.segmenter(ren.render(pose)), ren.true_row(pose)
    scan = unet.config.scan
    paper = triangle_scan(mask, dataclasses.replace(scan, wide_search=False))
    assert paper.valid and paper.shifts >= 1 and abs(paper.bottom_x - 256) < abs(gt.bottom_x - 256)
    det = triangle_scan(mask, scan)
    assert det.valid and det.shifts == 0 and det.confidence > 0.5
    assert abs(det.heading_error_deg - gt.heading_error_deg) < 2.0 and abs(det.bottom_x - gt.bottom_x) < 12.0
