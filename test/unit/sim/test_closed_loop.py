"""Closed loop in the rendered simulator (oracle perception: the true label through the scan):
the robot converges onto the row, the exit holds the heading on odometry, and sim-eval writes
its summary and figures."""

import json
import math

import pytest

from croprow_ros1.control.params import ExitParams, StateMachineParams
from croprow_ros1.sim.experiments import exit_experiment, servo, summary_line
from croprow_ros1.sim.loop import make_perception, run_trial
from croprow_ros1.sim.scenario import Scenario, scenario_from_dict

SHORT = scenario_from_dict({"field": {"rows": 3, "row_length": 4.0, "headland": 3.0},
                            "start": {"lateral": [0.1, 0.1], "heading_deg": [8.0, 8.0]}})


@pytest.mark.parametrize("law", ["ibvs", "p"])
def test_servo_converges_onto_the_row(law, need_visp):
    need_visp(law)
    tr = run_trial(SHORT, 0, make_perception("oracle"), "oracle", law, "servo")
    assert tr.frames[0].lateral == pytest.approx(0.1, abs=0.01)
    last = tr.frames[-1]
    assert abs(last.lateral) < 0.03 and abs(math.degrees(last.heading)) < 1.0
    assert last.row == tr.frames[0].row
    # frames where the true rows end above every anchor band have no row to follow (has_truth
    # False): the detector rightly reports none there
    assert sum(not f.valid for f in tr.frames if f.has_truth) <= 2


def test_exit_holds_heading_and_halts(need_visp):
    need_visp("ibvs")
    sc = scenario_from_dict({"field": {"rows": 3, "row_length": 4.0, "headland": 3.0},
                             "start": {"lateral": [0.0, 0.0], "heading_deg": [5.0, 5.0]}})
    # T_e = 6 s: 3 m at 0.5 m/s, the Husky is then clear of the row
    smp = StateMachineParams(rate_hz=15.0, exit=ExitParams(duration=6.0))
    tr = run_trial(sc, 1, make_perception("oracle"), "oracle", "ibvs", "exit", sm_params=smp)
    assert tr.halted and tr.final_state == "HALTED"
    states = [f.state for f in tr.frames]
    assert "EXITING" in states
    last = tr.frames[-1]
    assert last.s > sc.field.row_length  # it left the row
    assert abs(math.degrees(last.heading)) < 1.0 and abs(last.lateral) < 0.03
    assert any("tracking the row line" in t.reason for t in tr.transitions)
    # the paper's open-loop exit stays available
    paper = StateMachineParams(rate_hz=15.0, exit=ExitParams(duration=6.0, mode="decay"))
    tp = run_trial(sc, 1, make_perception("oracle"), "oracle", "ibvs", "exit", sm_params=paper)
    assert tp.halted and not any("holding heading" in t.reason for t in tp.transitions)


@pytest.mark.parametrize("rate", [6.0, 30.0])
def test_other_camera_rates_exit_and_halt(rate, need_visp):
    """A 6 Hz camera (the D435i's slowest colour rate) and a 30 Hz one run the same loop: the
    confirmation frames, grace times and exit distance are in frames and seconds, not tied to
    15 Hz."""
    need_visp("ibvs")
    sc = scenario_from_dict({"field": {"rows": 3, "row_length": 4.0, "headland": 3.0},
                             "camera": {"rate_hz": rate},
                             "start": {"lateral": [0.05, 0.05], "heading_deg": [5.0, 5.0]}})
    tr = run_trial(sc, 1, make_perception("oracle"), "oracle", "ibvs", "exit")
    assert tr.halted, [t.reason for t in tr.transitions]
    assert tr.frames[1].t - tr.frames[0].t == pytest.approx(1.0 / rate)
    last = tr.frames[-1]
    assert last.s > sc.field.row_length
    assert abs(math.degrees(last.heading)) < 1.5 and abs(last.lateral) < 0.03


def test_sim_eval_outputs(tmp_path):
    s = servo(SHORT, 1, 0, "oracle", "p", out=tmp_path / "servo")
    keys = {"trials", "mean_start_eps", "mean_final_eps", "frames_to_settle",
            "final_lateral_cm_mean", "final_lateral_cm_max", "final_heading_deg_mean",
            "final_heading_deg_max", "lost_frames", "render_fps"}
    saved = json.loads((tmp_path / "servo" / "summary.json").read_text())
    assert keys <= set(saved) and saved["trials"] == 1
    assert 0.0 <= s["mean_start_eps"] <= 1.0 and 0.0 <= s["mean_final_eps"] <= 1.0
    assert s["mean_final_eps_fixed"] > 0.95  # the oracle's errors are small in absolute terms
    assert (tmp_path / "servo" / "servo.png").stat().st_size > 10000
    assert summary_line(s).startswith("servo oracle+p 1 trials")
    # the one line a user reads gives the fixed-bound eps beside the run-normalised one
    assert f"fixed bounds {s['mean_final_eps_fixed']:.3f}" in summary_line(s)
    # per-frame record: one line per frame, the eps of the frames with a true row in [0, 1]
    import csv

    rows = list(csv.DictReader((tmp_path / "servo" / "frames.csv").open()))
    assert len(rows) == s["frames"]
    eps = [float(r["eps"]) for r in rows if r["has_truth"] == "1"]
    assert eps and all(0.0 <= x <= 1.0 for x in eps)
    assert float(rows[-1]["to_end_m"]) == pytest.approx(SHORT.field.row_length
                                                        - float(rows[-1]["s_m"]), abs=2e-3)
    e = exit_experiment(SHORT, 1, 0, "oracle", "p", out=tmp_path / "exit")
    assert {"trials", "halted", "max_heading_deg", "mean_heading_deg", "max_displacement_cm",
            "mean_displacement_cm"} <= set(e)
    assert (tmp_path / "exit" / "exit.png").stat().st_size > 10000


def test_unknown_perception_and_law():
    with pytest.raises(ValueError):
        make_perception("magic")
    with pytest.raises(ValueError):
        run_trial(Scenario(), 0, make_perception("oracle"), "oracle", "pid", "servo")
