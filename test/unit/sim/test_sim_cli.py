"""`croprow sim-eval`, `croprow synth` and `bench --stage render` from the command line."""

import json

import cv2

from croprow_ros1.cli import main


def test_bad_scenario_and_counts_fail_cleanly(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("field: {crops: maize}\n")
    assert main(["sim-eval", "servo", "--trials", "1", "--scenario", str(bad),
                 "--out", str(tmp_path / "o")]) == 2
    assert "unknown key" in capsys.readouterr().err
    assert main(["sim-eval", "exit", "--trials", "0", "--out", str(tmp_path / "o")]) == 2
    assert main(["synth", "--n", "0", "--out", str(tmp_path / "s")]) == 2


def test_synth_writes_crdld_layout(tmp_path, capsys):
    out = tmp_path / "synth"
    assert main(["synth", "--n", "3", "--seed", "2", "--out", str(out)]) == 0
    images = sorted((out / "image").iterdir())
    labels = sorted((out / "label").iterdir())
    assert len(images) == len(labels) == 3
    img, lab = cv2.imread(str(images[0])), cv2.imread(str(labels[0]), cv2.IMREAD_GRAYSCALE)
    assert img.shape == (512, 512, 3) and lab.shape == (512, 512) and lab.max() == 255
    assert "3 images" in capsys.readouterr().out


def test_sim_eval_oracle_prints_summary_last(tmp_path, capsys):
    sc = tmp_path / "s.yaml"
    sc.write_text("field: {rows: 3, row_length: 3.0, headland: 2.0}\n"
                  "start: {lateral: 0.05, heading_deg: 3.0}\n")
    assert main(["sim-eval", "servo", "--trials", "1", "--perception", "oracle", "--law", "p",
                 "--scenario", str(sc), "--frames", "30", "--quiet",
                 "--out", str(tmp_path / "o")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1].startswith("servo oracle+p 1 trials")
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["trials"] == 1 and 0 <= summary["mean_final_eps"] <= 1
    assert len(list((tmp_path / "o" / "frames").glob("*.png"))) == 3


def test_bench_render(capsys):
    assert main(["bench", "--stage", "render", "--n", "12"]) == 0
    assert "frames/s" in capsys.readouterr().out
