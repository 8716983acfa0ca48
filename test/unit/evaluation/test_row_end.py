"""Row-end decomposition (`croprow row-end`): the row's own plants as a line, and the per-frame
comparison of the loop's row, the mask's scan, the label's scan and the plants' line."""

import csv
import math

import cv2
import numpy as np
import pytest

from croprow_ros1.evaluation import row_end
from croprow_ros1.sim.field import Field
from croprow_ros1.sim.render import Camera, Renderer
from croprow_ros1.sim.scenario import scenario_from_dict

SHORT = scenario_from_dict({"field": {"rows": 3, "row_length": 4.0, "headland": 3.0},
                            "start": {"lateral": [0.03, 0.03], "heading_deg": [2.0, 2.0]}})


def test_centre_line_of_a_slanted_streak():
    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (200, 100), (260, 511), 255, 9)
    top, bottom = row_end.centre_line(m)
    # x = 200 + 60 (y - 100) / 411: at y = 0 185.4, at y = 511 260
    assert top == pytest.approx(200 - 60 * 100 / 411, abs=0.6)
    assert bottom == pytest.approx(260, abs=0.6)
    few = np.zeros((512, 512), np.uint8)
    few[10:20, 100:110] = 255
    assert row_end.centre_line(few) is None


def test_line_error_signs_follow_the_detection():
    e = row_end.LineError.of(250.0, 270.0, 256.0, 256.0)
    assert e.dtheta == pytest.approx(math.degrees(math.atan2(20, 511)))
    assert (e.dtop, e.dbottom) == (-6.0, 14.0)
    assert math.isnan(row_end.LineError.of(math.nan, 1.0, 0.0, 0.0).dtheta)


def test_plants_mask_holds_the_central_rows_plants_only():
    fld = Field(SHORT.field, seed=4)
    ren = Renderer(fld, Camera(SHORT.camera), seed=4)
    pose = fld.start_pose(0.0, 0.0, 0.5)
    gt = ren.true_row(pose)
    central = row_end.centre_line(row_end.plants_mask(ren, pose))
    left = row_end.centre_line(row_end.plants_mask(ren, pose, fld.central + 1))
    # the central row's plants scatter about its line by a few px (1.2 cm + 0.1 x size)
    assert abs(central[1] - gt.bottom_x) < 15 and abs(central[0] - gt.top_x) < 30
    # the neighbour's plants lie a row spacing to the left (x smaller at the bottom)
    assert gt.bottom_x - left[1] > 150


def test_oracle_decomposition_on_a_short_row(tmp_path):
    bins = row_end.run(SHORT, 1, 5, tmp_path, perception="oracle", law="p", sheet_trials=1)
    names = [b["bin_m"] for b in bins]
    assert "1.5-2" in names and "2-2.5" in names
    with open(tmp_path / "frames.csv") as fh:
        rows = list(csv.DictReader(fh))
    lab = np.array([float(r["label_dbottom"]) for r in rows])
    plants = np.array([float(r["plants_dbottom"]) for r in rows])
    # the scan reads the true label almost exactly; the row's own plants stand off its line
    assert np.nanmean(np.abs(lab)) < 0.5
    assert np.nanmean(np.abs(plants)) > 3 * np.nanmean(np.abs(lab))
    # the oracle's mask is the label: both scans agree
    np.testing.assert_allclose([float(r["mask_dbottom"]) for r in rows], lab, atol=1e-6)
    assert (tmp_path / "sheet.jpg").stat().st_size > 10000
    assert "| to the end [m] |" in (tmp_path / "table.md").read_text()
