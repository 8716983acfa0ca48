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
