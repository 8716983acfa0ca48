"""Near-field search for curved rows (perception.curved): a row on a 25 m radius seen at a start
heading of 10-20 deg crosses the anchor bands too slanted for the triangle scan and is too bent
for the wide search's straight line; its near part is found, and the row's end in view stays
the scan's (no near-field row there)."""

import dataclasses
import math

import cv2
import numpy as np
import pytest

from croprow_ros1 import SCAN_SIZE
from croprow_ros1.perception.curved import near_field_scan, row_continues, with_near_field
from croprow_ros1.perception.pipeline import PerceptionConfig, RowPerception
from croprow_ros1.perception.scan import ScanParams, prepare_mask, triangle_scan
from croprow_ros1.sim.field import Field
from croprow_ros1.sim.render import Camera, Renderer
from croprow_ros1.sim.scenario import scenario_from_dict

NODE_SCAN = PerceptionConfig().scan  # the nodes' scan (wide search on)


def rendered(R, lateral, heading_deg, along=0.0, length=8.0, seed=5):
    sc = scenario_from_dict({"field": {"curvature_radius": R, "row_length": length}})
    fld = Field(sc.field, seed=seed)
    ren = Renderer(fld, Camera(sc.camera), seed=seed)
    pose = fld.start_pose(lateral, math.radians(heading_deg), along)
    return ren.label(pose), ren.true_row(pose)


@pytest.mark.parametrize("R, lateral, heading", [(-25.0, 0.0, 10.0), (-25.0, 0.12, 12.3),
                                                 (-25.0, 0.2, 20.0), (25.0, -0.2, -20.0),
                                                 (-10.0, 0.0, 10.0)])
def test_curved_row_found_in_the_near_field(R, lateral, heading):
    label, gt = rendered(R, lateral, heading)
    scan = triangle_scan(label, NODE_SCAN)
    assert not scan.valid or scan.confidence < 0.3  # the scan alone: no good row
    det = RowPerception(PerceptionConfig(detector="exg")).detect_mask(label)
    assert det.valid and det.shifts == 0 and det.confidence >= 0.5
    # the central row (the ground truth's, a straight fit of the whole bent row in view, whose
    # bottom is the near part's)
    assert abs(det.bottom_x - gt.bottom_x) < (20.0 if abs(R) < 20 else 12.0)
    assert abs(det.heading_error_deg - gt.heading_error_deg) < (8.0 if abs(R) < 20 else 4.0)


def test_weak_neighbour_replaced_by_the_central_row():
    # seed 6, -6.3 deg: the paper's argmax anchor (anchor_peaks 1) takes the neighbour (bottom
    # 420, confidence 0.2), the near-field search replaces it by the central row
    label, gt = rendered(-25.0, 0.0153, -6.269, seed=6)
    scan = triangle_scan(label, dataclasses.replace(NODE_SCAN, anchor_peaks=1))
    assert scan.valid and abs(scan.bottom_x - gt.bottom_x) > 150 and scan.confidence < 0.3
    det = with_near_field(label, scan, NODE_SCAN)
    assert abs(det.bottom_x - gt.bottom_x) < 15.0 and det.confidence > 0.5
    # the nodes' scan tries the band's second peak too and finds the central row itself
    own = triangle_scan(label, NODE_SCAN)
    assert own.valid and abs(own.bottom_x - gt.bottom_x) < 15.0


@pytest.mark.parametrize("R, along, heading", [(math.inf, 3.0, 0.0), (math.inf, 3.4, 10.0),
                                               (math.inf, 3.9, 0.0), (-25.0, 3.0, 10.0),
                                               (-25.0, 3.4, 0.0)])
def test_row_end_in_view_stays_the_scans(R, along, heading):
    # 6 m rows, the end 1.6-2.6 m ahead (in the upper half of the image): the near field shows
    # a straight row, but that row does not go on up the image: no near-field row (it would
    # hide the row's end from the end-of-row logic)
    label, _ = rendered(R, 0.0, heading, along=along, length=6.0)
    assert near_field_scan(prepare_mask(label), NODE_SCAN) is None
    det = triangle_scan(label, NODE_SCAN)
    assert with_near_field(label, det, NODE_SCAN) is det


def test_good_rows_left_alone():
    label, _ = rendered(math.inf, 0.05, 5.0)
    det = triangle_scan(label, NODE_SCAN)
    assert det.valid and det.confidence >= 0.5
    assert with_near_field(label, det, NODE_SCAN) is det
    # the paper's scan (no wide search): no near-field search either
    paper = RowPerception(PerceptionConfig(detector="exg", scan=ScanParams()))
    curved, _ = rendered(-25.0, 0.0, 10.0)
    assert not paper.detect_mask(curved).valid


def test_row_continues_traces_a_bend_and_stops_at_an_end():
    m = np.zeros((SCAN_SIZE, SCAN_SIZE), np.float32)
    ys = np.arange(SCAN_SIZE)
    xs = 256 + 0.0006 * (SCAN_SIZE - 1 - ys) ** 2  # bends 157 px to the right at the top
    pts = np.column_stack([xs, ys]).astype(np.int32)
    cv2.polylines(m, [pts], False, 1.0, 6)
    x0, slope = float(xs[256]), -2 * 0.0006 * (SCAN_SIZE - 1 - 256)
    assert row_continues(m, x0, 256, slope, 51)
    assert not row_continues(m, x0 + 40.0, 256, slope, 51)  # off the row: nothing there
    cut = m.copy()
    cut[:150] = 0.0  # the row ends at y = 150
    assert not row_continues(cut, x0, 256, slope, 51)
    near = m.copy()
    near[:80] = 0.0  # the row ends at y = 80, above the top band's lower half
    assert not row_continues(near, x0, 256, slope, 51)
    gap = m.copy()
    gap[200:230] = 0.0  # a 30 px gap in the row
    assert row_continues(gap, x0, 256, slope, 51)
    gap[150:200] = 0.0  # an 80 px gap: no row
    assert not row_continues(gap, x0, 256, slope, 51)


def rendered_high(lateral, heading_deg, seed=100):
    """The camera at 1.4 m, 25 deg (it sees past the 6 m rows' end from their start)."""
    sc = scenario_from_dict({"camera": {"mount_height": 1.4, "tilt_deg": 25.0, "forward": 0.3}})
    fld = Field(sc.field, seed=seed)
    ren = Renderer(fld, Camera(sc.camera), seed=seed)
    pose = fld.start_pose(lateral, math.radians(heading_deg), 0.0)
    return ren.label(pose), ren.true_row(pose)


@pytest.mark.parametrize("lateral, heading", [(-0.15, -12.0), (0.2, 20.0), (0.0, -20.0)])
def test_acquisition_with_the_rows_end_in_view(lateral, heading):
    # a high camera sees the whole 6 m row and its end from the start: seen at 12-20 deg, the
    # scan finds no row (its shifted anchor's line is cut by the triangle; the wide search asks
    # for a full-height row)
    label, gt = rendered_high(lateral, heading)
    own = triangle_scan(label, NODE_SCAN)
    if own.valid:  # (-15 cm, -12 deg): the band's second anchor peak holds the central row
        assert abs(own.bottom_x - gt.bottom_x) < 12.0 and own.shifts in (1, 2)
    scan = triangle_scan(label, dataclasses.replace(NODE_SCAN, anchor_peaks=1))
    assert not scan.valid
    # while a row is followed the end in view stays the scan's
    assert with_near_field(label, scan, NODE_SCAN, tracking=True) is scan
    # before (no track: an acquisition) the near-field row, shifted, the end of row measured
    det = with_near_field(label, scan, NODE_SCAN, tracking=False)
    assert det.valid and det.shifts in (1, 2) and math.isfinite(det.eor_raw)
    assert det.eor_raw < 0.4 * SCAN_SIZE  # far ahead: above the exit band
    assert abs(det.bottom_x - gt.bottom_x) < 12.0
    assert abs(det.heading_error_deg - gt.heading_error_deg) < 2.0
    # the perception's first frame (no track yet) gets it, and the track starts on it
    per = RowPerception(PerceptionConfig(detector="exg"))
    first = per.process_mask(label)
    assert first.valid and first.tracked and abs(first.bottom_x - gt.bottom_x) < 12.0


def test_row_end_near_is_no_acquisition():
    # the end in the lower image half (the robot 1.5 m before a 6 m row's end): no near-field
    # row even without a track
    label, _ = rendered(math.inf, 0.0, 10.0, along=4.5, length=6.0)
    det = triangle_scan(label, NODE_SCAN)
    assert with_near_field(label, det, NODE_SCAN, tracking=False) is det


def test_weak_central_row_refitted_not_swapped_for_an_equally_central_neighbour():
    # curved.yaml seed 301's start (-4 cm, -12 deg): the image bottom lies about halfway between
    # two rows (bottoms 366 and 143 in the ground truth, 110 and 113 px off W/2); the scan took
    # the right one, too bent to be confident (0.10); the near field's W/2 rule alone picks the
    # other (its near part 104 px off W/2, the scan's row 99): the scan's row is refitted on its
    # near part instead, and acquired
    sc = scenario_from_dict({"field": {"curvature_radius": -25.0, "soil": "residue",
                                       "shadows": True, "row_length": 8.0}})
    fld = Field(sc.field, seed=301)
    ren = Renderer(fld, Camera(sc.camera), seed=301)
    pose = fld.start_pose(-0.0397, math.radians(-11.9886), 0.0)
    label, gt = ren.label(pose), ren.true_row(pose)
    scan = triangle_scan(label, NODE_SCAN)
    assert scan.valid and scan.confidence < 0.3 and abs(scan.bottom_x - gt.bottom_x) < 15
    assert abs(near_field_scan(prepare_mask(label), NODE_SCAN)[1] - gt.bottom_x) > 150
    det = with_near_field(label, scan, NODE_SCAN)
    assert det.confidence > 0.5 and abs(det.bottom_x - gt.bottom_x) < 15


def test_the_networks_row_whose_end_is_in_view_while_following():
    """The shipped U-Net's mask of heldout_camera_high (1.4 m, 25 deg) seed 0 frame 1
    (`test/fixtures/sim_row_end`): the row's end in view at y ~ 120, the row left of the centre
    and leaning (true top 170, bottom 198 px). The scan's shifted row is cut by the triangle
    (confidence about 0.4, below the state machine's 0.3 on other seeds); while the row is
    followed the near field's line of the same row holds it, with the scan's end of row."""
    import json
    from pathlib import Path

    fx = Path(__file__).resolve().parents[2] / "fixtures" / "sim_row_end"
    mask = cv2.imread(str(fx / "camera_high_seed0_frame1_mask.png"), cv2.IMREAD_GRAYSCALE)
    truth = json.loads((fx / "camera_high_seed0_frame1.json").read_text())
    scan = triangle_scan(mask, NODE_SCAN)
    assert scan.valid and scan.shifts == 1 and scan.confidence < 0.5
    per = RowPerception(PerceptionConfig(detector="mask"))
    first = per.process_mask(mask)  # no track yet: the acquisition's near-field row
    assert first.valid and first.confidence > 0.9
    det = per.process_mask(mask)    # following: the same row, as confident
    assert det.valid and det.tracked and det.confidence > 0.9
    assert det.shifts == scan.shifts and det.eor_raw == scan.eor_raw
    assert abs(det.anchor_x - truth["true_top_x"]) < 6 and abs(det.bottom_x - truth["true_bottom_x"]) < 4
