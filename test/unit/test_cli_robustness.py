"""`croprow detect` / `evaluate`: clear errors for a bad --out; an interrupted run keeps its rows."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from croprow_ros1.cli import main

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("command", ["detect", "evaluate"])
def test_out_below_a_file_is_a_clear_error(crdld_dir, tmp_path, capsys, command):
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    src = ["--images", str(crdld_dir / "image")] if command == "detect" else \
        ["--dataset", str(crdld_dir)]
    rc = main([command, *src, "--masks", str(crdld_dir / "label"),
               "--out", str(blocker / "sub" / "out.csv")])
    err = capsys.readouterr().err
    assert rc == 2 and "is a file, not a folder" in err and "Traceback" not in err


def test_detect_out_that_is_a_folder_is_a_clear_error(crdld_dir, tmp_path, capsys):
    rc = main(["detect", "--images", str(crdld_dir / "image"), "--masks", str(crdld_dir / "label"),
               "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "is a folder" in err


def test_evaluate_out_that_is_a_file_is_a_clear_error(crdld_dir, tmp_path, capsys):
    out = tmp_path / "report"
    out.write_text("x")
    rc = main(["evaluate", "--dataset", str(crdld_dir), "--masks", str(crdld_dir / "label"),
               "--out", str(out)])
    assert rc == 2 and "is a file, not a folder" in capsys.readouterr().err


def _copies(src: Path, dst: Path, n: int) -> None:
    dst.mkdir(parents=True)
    files = sorted(src.glob("*.jpg"))
    for i in range(n):
        os.symlink(files[i % len(files)], dst / f"{i}.jpg")


def _kill_after_rows(cmd, csv_path: Path, rows: int, timeout: float = 120.0) -> str:
    """Start ``cmd``, SIGKILL it once ``csv_path`` holds ``rows`` data rows; return the text.
    Fails when the rows only appear once the process has ended (held in a write buffer)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            text = csv_path.read_text() if csv_path.exists() else ""
            if text.count("\n") >= rows + 1:  # header + rows
                assert proc.poll() is None, "rows appeared only when the run ended"
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                return csv_path.read_text()
            assert proc.poll() is None, f"the run ended before {rows} rows were written"
            time.sleep(0.005)
        pytest.fail("no rows within the timeout")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_killed_detect_keeps_its_rows(crdld_dir, tmp_path):
    images = tmp_path / "image"
    _copies(crdld_dir / "image", images, 60)
    out = tmp_path / "rows.csv"
    text = _kill_after_rows([sys.executable, "-m", "croprow_ros1.cli", "detect", "--images",
                             str(images), "--threads", "1", "--out", str(out)], out, 3)
    lines = text.splitlines()
    assert lines[0].startswith("image,valid") and 4 <= len(lines) < 61  # killed mid-run
    assert text.endswith("\n")                 # whole rows only
    assert all(len(ln.split(",")) == len(lines[0].split(",")) for ln in lines)


def test_killed_evaluate_keeps_its_per_image_rows(crdld_dir, tmp_path):
    data = tmp_path / "data"
    _copies(crdld_dir / "image", data / "image", 60)
    _copies(crdld_dir / "label", data / "label", 60)
    out = tmp_path / "eval"
    text = _kill_after_rows([sys.executable, "-m", "croprow_ros1.cli", "evaluate", "--dataset",
                             str(data), "--threads", "1", "--out", str(out)],
                            out / "per_image.csv", 3)
    lines = text.splitlines()
    assert lines[0].startswith("image,class") and 4 <= len(lines) < 61 and text.endswith("\n")


POSE_DIR = REPO / "test" / "fixtures" / "crdld_pose"


def test_robustness_scores_the_nodes_scan_and_the_true_labels(tmp_path, capsys):
    """`croprow robustness` scans with the nodes' scan by default and also scans each shifted
    image's own true label: CRDLD v1 val 76.jpg at camera height x0.65 is a row the paper's scan
    misses even on the true label (`--scan paper`), the nodes' scan holds it."""
    import json

    args = ["robustness", "--dataset", str(POSE_DIR), "--detector", "exg", "--shifts", "camera_height_down",
            "--severities", "3"]
    for scan, label_failures in ((None, 0.0), ("paper", 1.0), ("nodes", 0.0)):
        out = tmp_path / str(scan)
        assert main([*args, "--out", str(out), *(["--scan", scan] if scan else [])]) == 0
        res = json.loads((out / "results.json").read_text())
        assert res["shifts"]["camera_height_down"]["3"]["label_scan"]["failures"] == label_failures
        assert f"{scan or 'nodes'}'s scan" in res["detector"]
    assert "the scan on the true labels: mean failures" in capsys.readouterr().out


def test_detect_masks_with_the_nodes_scan(tmp_path):
    """`--scan nodes` on mask files: the moved true label of 76.jpg (camera x0.65) holds a row
    for the nodes' scan and none for the paper's (the default of detect)."""
    import cv2
    import numpy as np

    from croprow_ros1.evaluation.ground_truth import binarize_label, load_label
    from croprow_ros1.evaluation.shifts import apply_shift
    from croprow_ros1.perception.imageio import read_color

    lab = binarize_label(load_label(POSE_DIR / "label" / "76.jpg"))
    img, moved = apply_shift("camera_height_down", 3, read_color(POSE_DIR / "image" / "76.jpg"), lab,
                             np.random.default_rng(0))
    for sub, arr in (("image", img), ("label", moved * 255)):
        (tmp_path / sub).mkdir()
        cv2.imwrite(str(tmp_path / sub / "76.png"), arr)
    valid = {}
    for scan in ("paper", "nodes"):
        out = tmp_path / f"{scan}.csv"
        assert main(["detect", "--images", str(tmp_path / "image"), "--masks", str(tmp_path / "label"),
                     "--out", str(out), "--scan", scan]) == 0
        valid[scan] = out.read_text().splitlines()[1].split(",")[1]
    assert valid == {"paper": "0", "nodes": "1"}
