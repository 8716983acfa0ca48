"""The slant measurement (`croprow slant`): the row at base_link read against the true one."""

import json
import math

import pytest

from croprow_ros1.evaluation import slant
from croprow_ros1.sim.scenario import scenario_from_dict

FIELD = scenario_from_dict({"field": {"rows": 5, "row_length": 6.0}})


def test_the_true_row_at_base_link_of_an_offset_turned_robot():
    # 5 cm left of the row, turned 10 deg left: the row lies right, turned right, further off
    lat, head = slant.true_row_in_base_link(0.05, math.radians(10.0))
    assert lat == pytest.approx(-0.05 / math.cos(math.radians(10.0)))
    assert head == pytest.approx(math.radians(-10.0))


def record(true_lat, true_head, det_lat, det_head):
    return {"true_lateral_m": true_lat, "true_heading_deg": true_head,
            "det_lateral_m": det_lat, "det_heading_deg": det_head}


def test_the_fit_recovers_gain_and_bias_and_leaves_neighbours_and_no_rows_out():
    rows = [record(lat, h, 0.7 * lat - 0.01, 0.9 * h + 0.2)
            for lat in (-0.05, 0.0, 0.05) for h in (-6.0, 0.0, 6.0)]
    rows.append(record(0.05, 6.0, 0.05 - 0.5, 2.0))      # the neighbour, a row spacing over
    rows.append(record(0.0, 0.0, math.nan, math.nan))    # no row
    s = slant.fit(rows, row_spacing=0.5)
    assert (s["frames"], s["no_row"], s["other_row"]) == (11, 1, 1)
    assert s["heading_deg"]["gain"] == pytest.approx(0.9)
    assert s["heading_deg"]["bias"] == pytest.approx(0.2)
    assert s["lateral_m"]["gain"] == pytest.approx(0.7)
    assert s["lateral_m"]["bias"] == pytest.approx(-0.01)
    assert s["lateral_m"]["residual_sd"] == pytest.approx(0.0, abs=1e-12)


def test_the_true_mask_is_read_perfectly_and_the_files_are_written(tmp_path):
    # the scan on the true label through the camera geometry: gain 1, no bias (a sign or a
    # frame error in the truth would show here as gain -1 or a bias)
    s = slant.run(FIELD, "field", tmp_path, seeds=[3], perception="oracle",
                  headings_deg=(-6.0, 0.0, 6.0), laterals=(-0.05, 0.05))
    assert s["frames"] == 6 and s["no_row"] == 0 and s["other_row"] == 0
    assert s["heading_deg"]["gain"] == pytest.approx(1.0, abs=0.01)
    assert s["heading_deg"]["bias"] == pytest.approx(0.0, abs=0.05)
    assert s["lateral_m"]["gain"] == pytest.approx(1.0, abs=0.01)
    assert s["lateral_m"]["bias"] == pytest.approx(0.0, abs=0.002)
    assert json.loads((tmp_path / "summary.json").read_text())["perception"] == "oracle"
    assert len((tmp_path / "frames.csv").read_text().splitlines()) == 7
    assert (tmp_path / "slant.png").stat().st_size > 10_000


def test_the_shipped_network_reads_the_default_camera_within_a_few_percent():
    # the default camera (1.0 m, 35 deg): the U-Net's heading gain 0.979, lateral 0.950 over 4
    # fields of 7 rows (docs/perception.md "Reading the row at base_link"); one field of 5 rows
    # and 6 poses here (its heading bias -0.83 deg: one field's plants)
    rows = slant.measure(FIELD, [0], "unet", headings_deg=(-6.0, 0.0, 6.0), laterals=(-0.05, 0.05))
    s = slant.fit(rows, FIELD.field.row_spacing)
    assert s["no_row"] == 0 and s["other_row"] == 0
    assert 0.85 <= s["heading_deg"]["gain"] <= 1.1
    assert abs(s["heading_deg"]["bias"]) <= 1.5
    assert 0.8 <= s["lateral_m"]["gain"] <= 1.1
