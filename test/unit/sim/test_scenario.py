"""Scenario YAML: the issue's keys, defaults = the paper's setting, unknown keys are errors."""

import math

import pytest

from croprow_ros1.sim.scenario import Scenario, load_scenario, scenario_from_dict

ISSUE_YAML = """
field: {crop: sugar_beet, rows: 7, row_spacing: 0.5, row_length: 6.0, curvature_radius: .inf,
        plant_spacing: 0.2, plant_size: 0.08, gap_fraction: 0.0, weed_density: 0.0,
        soil: bright, light: sunny, shadows: false}
camera: {width: 640, height: 480, fx: 615.0, fy: 615.0, mount_height: 1.0, tilt_deg: 35.0, forward: 0.4}
robot: {v: 0.5, omega_noise: 0.0, latency: 0.066}
start: {lateral: [-0.2, 0.2], heading_deg: [-20.0, 20.0]}
"""


def test_issue_keys_load_and_equal_defaults(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(ISSUE_YAML)
    sc = load_scenario(p)
    d = Scenario()
    assert sc.field == d.field and sc.camera == d.camera and sc.robot == d.robot
    assert sc.start == d.start
    assert math.isinf(sc.field.curvature_radius)
    assert sc.name == "s"


def test_empty_file_is_default(tmp_path):
    p = tmp_path / "e.yaml"
    p.write_text("")
    assert load_scenario(p).field == Scenario().field


@pytest.mark.parametrize("data, match", [
    ({"feild": {}}, "unknown scenario section"),
    ({"field": {"crops": "maize"}}, "unknown key"),
    ({"field": {"crop": "wheat"}}, "crop"),
    ({"field": {"rows": 2.5}}, "rows"),
    ({"field": {"curvature_radius": 1.0}}, "curvature_radius"),
    ({"camera": {"tilt_deg": 95}}, "tilt_deg"),
    ({"camera": {"rate_hz": 0.5}}, "rate_hz"),
    ({"robot": {"v": 2.0}}, "v"),
    ({"start": {"lateral": [0.3, -0.3]}}, "lateral"),
    ({"field": {"shadows": "yes"}}, "shadows"),
    ({"field": {"row_spacing": float("nan")}}, "row_spacing"),
])
def test_bad_scenarios_raise(data, match):
    with pytest.raises(ValueError, match=match):
        scenario_from_dict(data)


def test_signed_radius_and_partial_sections():
    sc = scenario_from_dict({"field": {"crop": "maize", "curvature_radius": -20}, "start": {}})
    assert sc.field.crop == "maize" and sc.field.curvature_radius == -20
    assert sc.field.rows == 7 and sc.camera.width == 640


def test_missing_file():
    with pytest.raises(FileNotFoundError):
        load_scenario("/nonexistent/scenario.yaml")


def test_shipped_scenarios_load():
    from pathlib import Path

    files = sorted((Path(__file__).resolve().parents[3] / "scenarios").glob("*.yaml"))
    assert len(files) >= 5
    for f in files:
        load_scenario(f)
    assert load_scenario(files[[f.stem for f in files].index("default")]) == \
        Scenario(name="default")
