"""A field plan in the rendered simulator (oracle perception): rows, headland turns into the
intended rows, re-acquisition, no wheel on a crop row, the footprint inside the headland."""

import json
import math

import pytest

from croprow_ros1.control.params import TurnParams
from croprow_ros1.sim.field import Field
from croprow_ros1.sim.field_run import (
    field_experiment,
    field_scenario,
    run_field_trial,
    summary_line,
    wheel_row_contacts,
)
from croprow_ros1.sim.loop import make_perception
from croprow_ros1.sim.scenario import scenario_from_dict

SHORT = scenario_from_dict({"field": {"rows": 3, "row_length": 3.0, "headland": 3.0}})


@pytest.mark.parametrize("law,row_step", [("ibvs", 1), ("p", -1)])
def test_three_rows_serpentine_onto_the_intended_rows(law, row_step, need_visp):
    need_visp(law)
    tr = run_field_trial(SHORT, 0, make_perception("oracle"), "oracle", law, rows=3,
                         row_step=row_step)
    assert tr.final_state == "HALTED" and "field done" in tr.final_reason
    assert tr.rows_completed == 3
    assert [x["outcome"] for x in tr.turns] == ["ok", "ok"]
    # serpentine: each turn one row further over, alternating sides
    assert [x["target"] - x["from"] for x in tr.turns] == [row_step, row_step]
    assert [x["step"] for x in tr.turns] == [row_step, -row_step]
    for x in tr.turns:
        assert x["entry_lateral_cm"] < 5.0 and x["entry_heading_deg"] < 3.0
    assert tr.crossings == 0
    assert 0.5 < tr.headland_max < SHORT.field.headland
    states = [f.state for f in tr.frames]
    for s in ("FOLLOWING", "EXITING", "TURNING", "ACQUIRING"):
        assert s in states
    assert "SAFE_STOP" not in states


def test_a_turn_two_rows_over_acquires_the_target_row_not_the_swept_neighbour(need_visp):
    """A U turn of two rows (r 0.5 m) ends on the target row with the row track on a
    neighbour its last arc swept across: unless the detector is reset when the re-acquisition
    starts, the approach never sees its row and drifts onto the crop (4 crossings)."""
    need_visp("ibvs")
    sc = scenario_from_dict({"field": {"rows": 3, "row_length": 4.0, "headland": 4.0}})
    tr = run_field_trial(sc, 9800, make_perception("oracle"), "oracle", "ibvs", rows=2,
                         row_step=2)
    assert [x["outcome"] for x in tr.turns] == ["ok"]
    assert tr.turns[0]["target"] - tr.turns[0]["from"] == 2
    assert tr.rows_completed == 2 and tr.crossings == 0


def test_field_scenario_has_a_row_beyond_each_outer_row():
    sc, first = field_scenario(SHORT, 6, 1)
    assert sc.field.rows == 8 and first == 1
    sc, first = field_scenario(SHORT, 6, -1)
    assert first == 6
    sc, _ = field_scenario(SHORT, 3, 2)
    assert sc.field.rows == 7


def test_wheel_contacts_with_a_crop_row():
    fld = Field(SHORT.field.__class__(rows=3, row_length=3.0, texture_res=0.02), seed=0)
    tp = TurnParams()
    centred = (1.0, 0.0, 0.0)                 # straddling the central row: wheels between rows
    assert not wheel_row_contacts(fld, centred, tp).any()
    on_row = (1.0, tp.track_width / 2, 0.0)   # the right wheels on the central row
    c = wheel_row_contacts(fld, on_row, tp)
    assert c[:, fld.central].sum() == 2          # (the left ones on the left row: 0.555 > 0.5 m)
    across = (1.0, 0.25, math.pi / 2)         # turned across the rows, between two of them
    assert wheel_row_contacts(fld, across, tp).sum() >= 2
    in_headland = (4.5, tp.track_width / 2, 0.0)
    assert not wheel_row_contacts(fld, in_headland, tp).any()


def test_field_experiment_writes_summary_and_map(tmp_path):
    s = field_experiment(SHORT, 1, 3, "oracle", "p", tmp_path, rows=2)
    data = json.loads((tmp_path / "summary.json").read_text())
    for key in ("trials", "rows_completed_mean", "switch_success_rate", "wrong_row_switches",
                "mean_entry_lateral_cm", "mean_entry_heading_deg", "crop_crossings"):
        assert key in data
    assert data["trials"] == 1 and data["rows_completed_mean"] == 2.0
    assert data["switch_success_rate"] == 1.0 and data["wrong_row_switches"] == 0
    assert (tmp_path / "field.png").stat().st_size > 10000
    # where it ended: halted on the second row (start row 1, one to the left), past the end it
    # drove towards (the second row runs back to s = 0), on the row line
    end = data["trial_ends"][0]
    assert end["state"] == "HALTED" and end["rows_completed"] == 2 and end["row"] == 2
    assert -SHORT.field.headland < end["s_m"] < 0.0 and abs(end["lateral_cm"]) < 5.0
    # both exits (one per direction of travel) started the same distance before their row's
    # end (1.59 m measured), about where the turn planner puts it (TurnParams.row_end_ahead)
    ex = data["exit_start_before_end_m"]
    assert 0.0 < ex["min"] <= ex["mean"] <= ex["max"] < ex["min"] + 0.1
    assert abs(ex["mean"] - data["row_end_ahead_m"]) < 0.3
    assert "switch success 1.000" in summary_line(s)
