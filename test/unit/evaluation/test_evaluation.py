"""evaluate_dataset end to end on the CRDLD fixtures (written to a tmp folder)."""

import csv
import json
import shutil
from pathlib import Path

import cv2
import pytest

from croprow_ros1.evaluation.classes import class_of_index, get_class, load_classes
from croprow_ros1.evaluation.report import DatasetError, evaluate_dataset, heatmap_cells
from croprow_ros1.perception.baseline_exg import detect_exg
from croprow_ros1.perception.detection import RowDetection

FIX = Path(__file__).resolve().parents[2] / "fixtures" / "crdld"


def exg(path: Path) -> RowDetection:
    return detect_exg(cv2.imread(str(path)))


def _copy(tmp_path: Path) -> Path:
    d = tmp_path / "ds"
    shutil.copytree(FIX, d)
    return d


def test_classes_table():
    cl = load_classes()
    assert len(cl) == 50
    assert get_class(50).categories == ("d", "e", "f") and get_class(50).crop == "maize"
    assert sum(c.crop == "sugar_beet" for c in cl.values()) == 43
    assert class_of_index(0, 10) == 1 and class_of_index(499, 10) == 50
    assert heatmap_cells(("a", "c")) == [(2, 0)]
    assert heatmap_cells(("c",)) == [(2, 2)]
    assert heatmap_cells(("d", "e", "f")) == [(3, 4), (3, 5)]


def test_end_to_end_with_classes(tmp_path):
    out = tmp_path / "out"
    s = evaluate_dataset(FIX, exg, out, images_per_class=2, progress=False)
    for f in ["per_image.csv", "summary.json", "report.md", "per_class.csv", "per_variation.csv",
              "per_crop.csv", "heatmap_sugar_beet_eps_paper.png", "heatmap_maize_eps_fixed.png",
              "variations.png"]:
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    rows = list(csv.DictReader(open(out / "per_image.csv")))
    assert len(rows) == 8 and s["overall"]["n"] == 8
    # stem 0 -> class 1 (a), 17 -> 9 (b d), 42 -> 22 (d f), 88 -> 45 (maize c i), 123 -> none
    by = {r["image"]: r for r in rows}
    assert by["0.jpg"]["class"] == "1" and by["17.jpg"]["class"] == "9"
    assert by["88.jpg"]["crop"] == "maize" and by["123.jpg"]["class"] == ""
    summary = json.loads((out / "summary.json").read_text())
    assert summary["overall"]["eps_paper"] == pytest.approx(s["overall"]["eps_paper"])
    # classes are scored with the whole set's largest errors (>= their own): never below local
    for c in summary["per_class"].values():
        assert c["eps_paper"] >= c["eps_paper_local"] - 1e-12
    assert set(summary["per_class"]) == {"1", "9", "22", "45"}
    assert summary["per_variation"]["d"]["n_classes"] == 2  # classes 9 (b d), 22 (d f)
    assert summary["per_variation"]["e"]["n_classes"] == 0
    d_mean = (summary["per_class"]["9"]["eps_fixed"] + summary["per_class"]["22"]["eps_fixed"]) / 2
    assert summary["per_variation"]["d"]["eps_fixed"] == pytest.approx(d_mean)
    report = (out / "report.md").read_text()
    assert f"{100 * s['overall']['eps_paper']:.2f}" in report
    assert f"{100 * s['overall']['eps_fixed']:.2f}" in report
    assert "83.88" in report  # the paper's column


def test_end_to_end_without_classes(tmp_path):
    s = evaluate_dataset(FIX, exg, tmp_path / "o", progress=False)
    assert "per_class" not in s and not (tmp_path / "o" / "per_class.csv").exists()
    assert 0.0 < s["overall"]["eps_fixed"] <= 1.0


def test_missing_label_is_a_clear_error(tmp_path):
    d = _copy(tmp_path)
    (d / "label" / "42.jpg").unlink()
    (d / "label" / "88.jpg").unlink()
    with pytest.raises(DatasetError, match=r"no label for 2 of 8 images: 42\.jpg, 88\.jpg"):
        evaluate_dataset(d, exg, tmp_path / "o", progress=False)


def test_unusable_label_is_a_clear_error(tmp_path):
    d = _copy(tmp_path)
    (d / "label" / "17.jpg").write_bytes(b"not a jpeg")
    with pytest.raises(DatasetError, match=r"17\.jpg"):
        evaluate_dataset(d, exg, tmp_path / "o", progress=False)


def test_unreadable_image_and_crashing_detector_are_failures(tmp_path):
    d = _copy(tmp_path)
    (d / "image" / "160.jpg").write_bytes(b"garbage")

    def flaky(path: Path) -> RowDetection:
        if path.stem == "201":
            raise RuntimeError("boom")
        if path.stem == "249":
            return RowDetection.invalid()
        return exg(path)

    s = evaluate_dataset(d, flaky, tmp_path / "o", images_per_class=2, progress=False)
    rows = {r["image"]: r for r in csv.DictReader(open(tmp_path / "o" / "per_image.csv"))}
    assert len(rows) == 8 and s["overall"]["n_failures"] == 3
    assert s["overall"]["failures"] == pytest.approx(3 / 8)
    assert rows["160.jpg"]["failure"] == "1" and rows["160.jpg"]["error"] == "unreadable image"
    assert rows["201.jpg"]["error"] == "RuntimeError: boom"
    assert rows["249.jpg"]["error"] == "no detection"
    assert s["overall"]["theta_max"] == 90.0
    report = (tmp_path / "o" / "report.md").read_text()
    assert "RuntimeError: boom" in report and "unreadable image" in report
