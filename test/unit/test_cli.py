"""The `croprow` command line end to end on CRDLD fixture images."""

import csv
import json
import shutil
import subprocess
import sys

import pytest

from croprow_ros1.cli import CSV_HEADER, main


def _rows(path):
    with open(path, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        return header, list(r)


def test_detect_on_label_masks(crdld_dir, tmp_path):
    out = tmp_path / "d.csv"
    assert main(["detect", "--images", str(crdld_dir / "image"), "--masks", str(crdld_dir / "label"),
                 "--out", str(out), "--overlays", str(tmp_path / "ov")]) == 0
    header, rows = _rows(out)
    assert header == CSV_HEADER == ["image", "valid", "anchor_x", "anchor_y", "bottom_x", "bottom_y",
                                    "heading_error_deg", "lateral_offset_px", "shifts", "eor_raw",
                                    "confidence", "tracked", "raw_valid", "raw_bottom_x", "eor_detected"]
    assert len(rows) == 8 and all(r[1] == "1" for r in rows)
    assert all(0.0 < float(r[10]) <= 1.0 for r in rows)
    for r in rows:
        assert float(r[5]) == 511 and float(r[3]) == 0
        ax, bx, theta = float(r[2]), float(r[4]), float(r[6])
        assert (theta > 0) == (bx > ax) or abs(theta) < 1e-9  # positive: bottom right of top
        assert float(r[7]) == pytest.approx(bx - 256)
    assert len(list((tmp_path / "ov").glob("*.png"))) == 8


def test_detect_keeps_bad_images_as_invalid_rows(crdld_dir, tmp_path, capsys):
    images = tmp_path / "image"
    shutil.copytree(crdld_dir / "image", images)
    (images / "999.jpg").write_bytes(b"\xff\xd8 broken jpeg")
    out = tmp_path / "d.csv"
    assert main(["detect", "--images", str(images), "--detector", "exg", "--out", str(out)]) == 0
    _, rows = _rows(out)
    assert len(rows) == 9
    broken = next(r for r in rows if r[0] == "999.jpg")
    assert broken[1] == "0" and broken[2] == ""
    assert "999.jpg" in capsys.readouterr().err


def test_detect_reports_a_truncated_jpeg_as_unreadable(crdld_dir, tmp_path, capsys):
    """libjpeg decodes a truncated JPEG with a warning only; it must not be scored as a row."""
    images = tmp_path / "image"
    images.mkdir()
    data = (crdld_dir / "image" / "0.jpg").read_bytes()
    (images / "0.jpg").write_bytes(data)
    (images / "1.jpg").write_bytes(data[: len(data) * 2 // 3])
    out = tmp_path / "d.csv"
    assert main(["detect", "--images", str(images), "--detector", "exg", "--out", str(out)]) == 0
    _, rows = _rows(out)
    by_name = {r[0]: r for r in rows}
    assert by_name["0.jpg"][1] == "1" and by_name["1.jpg"][1] == "0"
    err = capsys.readouterr().err
    assert "1.jpg" in err and "truncated" in err


def test_detect_missing_mask_is_invalid_row(crdld_dir, tmp_path):
    masks = tmp_path / "masks"
    shutil.copytree(crdld_dir / "label", masks)
    (masks / "0.jpg").unlink()
    out = tmp_path / "d.csv"
    main(["detect", "--images", str(crdld_dir / "image"), "--masks", str(masks), "--out", str(out)])
    _, rows = _rows(out)
    assert len(rows) == 8 and [r[1] for r in rows if r[0] == "0.jpg"] == ["0"]


def test_detect_with_missing_model_fails_clearly(crdld_dir, tmp_path, capsys):
    rc = main(["detect", "--images", str(crdld_dir / "image"), "--model", str(tmp_path / "no.onnx"),
               "--out", str(tmp_path / "d.csv")])
    assert rc == 2 and "no.onnx" in capsys.readouterr().err


def test_detect_unet_default_model(crdld_dir, tmp_path):
    out = tmp_path / "d.csv"
    assert main(["detect", "--images", str(crdld_dir / "image"), "--out", str(out)]) == 0
    _, rows = _rows(out)
    assert sum(r[1] == "1" for r in rows) >= 7


def test_evaluate_on_label_masks(crdld_dir, tmp_path, capsys):
    out = tmp_path / "eval"
    assert main(["evaluate", "--dataset", str(crdld_dir), "--masks", str(crdld_dir / "label"),
                 "--images-per-class", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    summary = json.loads(printed[printed.index("{"):printed.rindex("}") + 1])
    assert (out / "report.md").exists()
    with open(out / "per_image.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == summary["n"] == 8 and summary["n_failures"] == 0
    dth = [float(r["dtheta"]) for r in rows]
    dp = [float(r["dp"]) for r in rows]
    for r in rows:  # the errors are the detection against the ground truth
        assert float(r["dtheta"]) == pytest.approx(
            abs(float(r["det_heading_error_deg"]) - float(r["gt_heading_error_deg"])), abs=2e-4)
        assert float(r["dp"]) == pytest.approx(
            abs(float(r["det_bottom_x"]) - float(r["gt_bottom_x"])), abs=2e-3)
    # eps_fixed (bounds 90 deg, 512 px) and eps_paper (the set's own maxima), from the rows
    fixed = 1 - sum(t / 90 + p / 512 for t, p in zip(dth, dp)) / (2 * len(rows))
    paper = 1 - sum(t / max(dth) + p / max(dp) for t, p in zip(dth, dp)) / (2 * len(rows))
    assert summary["eps_fixed"] == pytest.approx(fixed, abs=1e-4)
    assert summary["eps_paper"] == pytest.approx(paper, abs=1e-4)
    assert summary["theta_max"] == pytest.approx(max(dth)) and summary["offset_max"] == \
        pytest.approx(max(dp))
    assert summary["theta_median"] < 1.0  # the scan on the label masks finds the labelled rows


def test_bench_scan_prints_figures(capsys, tmp_path):
    assert main(["bench", "--stage", "scan", "--n", "50", "--json", str(tmp_path / "b.json")]) == 0
    printed = capsys.readouterr().out
    b = json.loads((tmp_path / "b.json").read_text())
    assert b["n"] == 50 and 0.0 < b["scan_ms"] <= b["scan_ms_p90"] < 1000.0
    assert f"median {b['scan_ms']:.3f} ms" in printed


def test_console_entry_point_help():
    r = subprocess.run([sys.executable, "-m", "croprow_ros1.cli", "--help"], capture_output=True, text=True)
    assert r.returncode == 0
    for cmd in ("detect", "evaluate", "bench", "train", "export"):
        assert cmd in r.stdout


def test_detect_sequence_tracks_and_reports_flips(crdld_dir, tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert main(["detect", "--images", str(crdld_dir / "image"), "--masks", str(crdld_dir / "label"),
                 "--out", str(out), "--sequence"]) == 0
    printed = capsys.readouterr().out
    assert "frame's own scan:" in printed and "tracked row:" in printed
    header, rows = _rows(out)
    assert len(rows) == 8 and rows[0][header.index("tracked")] == "1"
    assert all(r[header.index("raw_valid")] == "1" for r in rows)
    assert main(["detect", "--images", str(crdld_dir / "image"), "--masks", str(crdld_dir / "label"),
                 "--out", str(out), "--sequence", "--no-track"]) == 0
    header, rows = _rows(out)
    assert all(r[header.index("tracked")] == "0" for r in rows)


def test_cli_law_choices_are_the_control_laws():
    from croprow_ros1 import cli, control

    assert cli.LAWS == control.LAWS
    assert cli.law_name("plaw") == "p"
