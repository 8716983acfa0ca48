"""Shift suite, shift benchmark and the no-row set."""

import json
from pathlib import Path

import numpy as np
import pytest

from croprow_ros1.evaluation.ground_truth import binarize_label, central_row_from_label, load_label
from croprow_ros1.evaluation.norow import make_no_row_set, score_no_row
from croprow_ros1.evaluation.robustness import run_robustness, subsample
from croprow_ros1.evaluation.shifts import SHIFTS, apply_shift
from croprow_ros1.perception.baseline_exg import detect_exg
from croprow_ros1.perception.detection import RowDetection
from croprow_ros1.perception.imageio import list_images, read_color


def _pair(crdld_dir):
    img = list_images(crdld_dir / "image")[0]
    lab = binarize_label(load_label(list_images(crdld_dir / "label")[0]))
    return read_color(img), lab


@pytest.mark.parametrize("name", list(SHIFTS))
def test_every_shift_at_every_severity(crdld_dir, name):
    bgr, lab = _pair(crdld_dir)
    prev = 0.0
    for sev in (1, 2, 3):
        img, lab2 = apply_shift(name, sev, bgr, lab, np.random.default_rng(0))
        assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
        assert lab2.shape == lab.shape
        if SHIFTS[name].kind != "geometric":
            assert lab2 is lab  # photometric and optical shifts leave the label
        if img.shape == bgr.shape:
            change = float(np.abs(img.astype(float) - bgr).mean())
            assert change > 0.5  # it does something
            if SHIFTS[name].kind != "geometric" and name not in ("low_light", "shadows"):
                assert change >= prev - 0.5  # and more at a higher severity
            prev = change
    with pytest.raises(ValueError):
        apply_shift(name, 4, bgr, lab, np.random.default_rng(0))
    with pytest.raises(ValueError):
        apply_shift("nope", 1, bgr, lab, np.random.default_rng(0))


def test_geometric_shifts_move_the_ground_truth(crdld_dir):
    bgr, lab = _pair(crdld_dir)
    gt = central_row_from_label(lab)
    _, lab2 = apply_shift("camera_roll", 3, bgr, lab, np.random.default_rng(0))
    gt2 = central_row_from_label(lab2)
    assert abs(gt2.heading_error_deg - gt.heading_error_deg) > 3.0


def test_subsample():
    assert subsample(list(range(10)), None) == list(range(10))
    assert subsample(list(range(10)), 3) == [0, 4, 9]
    with pytest.raises(ValueError):
        subsample(list(range(10)), 0)


def test_robustness_run_writes_tables_and_plot(crdld_dir, tmp_path):
    res = run_robustness(crdld_dir, lambda bgr: detect_exg(bgr), tmp_path,
                         shifts=["contrast", "camera_roll"], severities=(1, 3), n=3, progress=False,
                         description="exg")
    for f in ("per_image.csv", "results.json", "table.md", "robustness.png"):
        assert (tmp_path / f).stat().st_size > 0
    assert res["n_images"] == 3 and set(res["shifts"]) == {"contrast", "camera_roll"}
    assert set(res["summary"]) == {"1", "3"}
    assert json.loads((tmp_path / "results.json").read_text())["clean"]["n"] == 3
    assert "| contrast |" in (tmp_path / "table.md").read_text()
    with pytest.raises(ValueError):
        run_robustness(crdld_dir, detect_exg, tmp_path, shifts=["nope"])


def test_robustness_counts_a_blind_detector_as_failing(crdld_dir, tmp_path):
    from croprow_ros1.perception.detection import RowDetection

    res = run_robustness(crdld_dir, lambda bgr: RowDetection.invalid(), tmp_path, shifts=["jpeg"],
                         severities=(2,), n=2, progress=False)
    assert res["clean"]["failures"] == 1.0 and res["shifts"]["jpeg"]["2"]["failures"] == 1.0


POSE_DIR = Path(__file__).resolve().parents[2] / "fixtures" / "crdld_pose"


def test_the_scan_on_the_true_label_separates_the_scan_from_the_detector(tmp_path):
    """CRDLD v1 val 76.jpg, camera 0.65 x lower: the central row runs at 6.9 deg to x = 441 at
    the bottom. The paper's scan finds no row even on the moved true label (the slanted line
    gives the top band's best anchor column 22 row pixels, threshold 40; below it the row has
    left the anchor columns): a failure no network could remove. The nodes' scan (wide search)
    holds it; a detector that reports the true row scores no failure."""
    from croprow_ros1.perception.pipeline import PerceptionConfig, RowPerception
    from croprow_ros1.perception.scan import ScanParams, triangle_scan

    nodes = RowPerception(PerceptionConfig(detector="mask", scan=ScanParams(wide_search=True)))
    kw = dict(shifts=["camera_height_down", "contrast"], severities=(3,), progress=False)
    paper = run_robustness(POSE_DIR, lambda bgr: RowDetection.invalid(), tmp_path / "p",
                           label_fn=lambda m: triangle_scan(m, ScanParams()), **kw)
    cell = paper["shifts"]["camera_height_down"]["3"]
    assert cell["failures"] == 1.0
    assert cell["label_scan"]["failures"] == 1.0 and cell["label_scan"]["detector_only_failures"] == 0.0
    # unmoved (photometric shift, clean): the paper's scan holds the true label's row
    assert paper["shifts"]["contrast"]["3"]["label_scan"]["failures"] == 0.0
    assert paper["clean"]["label_scan"]["failures"] == 0.0
    held = run_robustness(POSE_DIR, lambda bgr: RowDetection.invalid(), tmp_path / "n",
                          label_fn=nodes.detect_mask, **kw)
    cell = held["shifts"]["camera_height_down"]["3"]
    assert cell["label_scan"]["failures"] == 0.0 and cell["label_scan"]["detector_only_failures"] == 1.0
    text = (tmp_path / "n" / "table.md").read_text()
    assert "the detector's share" in text
    assert "label_failure" in (tmp_path / "n" / "per_image.csv").read_text()

    # a detector that scans the moved true label itself (a perfect network): no failure at all
    def perfect(bgr):
        lab = binarize_label(load_label(POSE_DIR / "label" / "76.jpg"))
        moved = apply_shift("camera_height_down", 3, read_color(POSE_DIR / "image" / "76.jpg"), lab,
                            np.random.default_rng(0))[1]
        return nodes.detect_mask(moved.astype(np.float32))

    ok = run_robustness(POSE_DIR, perfect, tmp_path / "q", shifts=["camera_height_down"], severities=(3,),
                        progress=False, label_fn=nodes.detect_mask)
    assert ok["shifts"]["camera_height_down"]["3"]["failures"] == 0.0
    assert ok["shifts"]["camera_height_down"]["3"]["offset_max"] < 5.0


@pytest.mark.parametrize("bottom, confidence, shifts, wrong", [
    (480.0, 1.0, 0, 1.0), (480.0, 0.29, 0, 0.0), (None, 1.0, 0, 0.0), (480.0, 1.0, 3, 0.0)])
def test_confident_wrong_counts_wrong_rows_the_state_machine_would_steer_by(
        tmp_path, bottom, confidence, shifts, wrong):
    """A row far off the true one at or above the state machine's min_confidence (0.3) is a wrong
    row steered by; below it, the true row itself, or a row from the fallback anchor (shifts 3,
    the paper's scoring: valid, never steered by) is not."""
    lab = binarize_label(load_label(POSE_DIR / "label" / "76.jpg"))
    gt = central_row_from_label(lab)
    top, bot = (gt.top_x, gt.bottom_x) if bottom is None else (gt.top_x, bottom)

    def det(bgr):
        return RowDetection.from_points(top, 0.0, bot, 511.0, confidence=confidence, shifts=shifts)

    res = run_robustness(POSE_DIR, det, tmp_path, shifts=["contrast"], severities=(2,), progress=False)
    assert res["clean"]["confident_wrong"] == wrong
    assert res["shifts"]["contrast"]["2"]["confident_wrong"] == wrong
    assert res["summary"]["2"]["mean_confident_wrong"] == wrong
    assert "wrong rows steered by" in (tmp_path / "table.md").read_text()


def test_row_recall_tells_a_mask_without_the_row_from_one_the_scan_missed(tmp_path):
    """A detector that returns its mask gets the mask's recall of the true row per image: the moved
    true label as the mask shows the row on (nearly) all its rows, an empty mask on none; the
    detector's own failures report their median recall."""
    from croprow_ros1.perception.pipeline import PerceptionConfig, RowPerception
    from croprow_ros1.perception.scan import ScanParams

    nodes = RowPerception(PerceptionConfig(detector="mask", scan=ScanParams(wide_search=True)))
    lab = binarize_label(load_label(POSE_DIR / "label" / "76.jpg"))
    moved = apply_shift("camera_height_down", 3, read_color(POSE_DIR / "image" / "76.jpg"), lab,
                        np.random.default_rng(0))[1].astype(np.float32)
    kw = dict(shifts=["camera_height_down"], severities=(3,), progress=False, label_fn=nodes.detect_mask)
    seen = run_robustness(POSE_DIR, lambda bgr: (moved, RowDetection.invalid()), tmp_path / "a", **kw)
    blind = run_robustness(POSE_DIR, lambda bgr: (np.zeros_like(moved), RowDetection.invalid()),
                           tmp_path / "b", **kw)
    a, b = (r["shifts"]["camera_height_down"]["3"]["label_scan"] for r in (seen, blind))
    assert a["detector_only_failures"] == b["detector_only_failures"] == 1.0
    assert a["detector_only_row_recall_median"] > 0.95 and b["detector_only_row_recall_median"] == 0.0
    assert "median row recall" in (tmp_path / "a" / "table.md").read_text()
    assert "row_recall" in (tmp_path / "a" / "per_image.csv").read_text()


def test_no_row_set_and_score(crdld_dir, tmp_path):
    paths = make_no_row_set(tmp_path / "nr", crdld_dir / "image", n_per_kind=1, seed=1)
    assert len(paths) == 8 and all(p.stat().st_size > 0 for p in paths)
    from croprow_ros1.perception.detection import RowDetection

    always = score_no_row(lambda bgr: RowDetection.from_points(250, 0, 260, 511, confidence=0.3),
                          tmp_path / "nr", thresholds=(0.0, 0.5))
    assert always["share_valid_at_or_above"] == {"0": 1.0, "0.5": 0.0}
    assert always["per_kind"]["rot90"] == {"n": 1, "valid": 1}


def test_reliability_separates_right_from_wrong_rows(tmp_path):
    import csv

    from croprow_ros1.evaluation.reliability import load_rows, reliability, write_report
    from croprow_ros1.evaluation.robustness import FIELDS

    path = tmp_path / "per_image.csv"
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        for i in range(40):  # right rows confident, wrong rows not
            wrong = i % 4 == 0
            w.writerow({"shift": "clean", "severity": 0, "image": f"{i}.jpg", "valid": 1,
                        "confidence": 0.15 if wrong else 0.9, "shifts": 0, "dtheta": 8.0 if wrong else 0.5,
                        "dp": 80.0 if wrong else 3.0, "failure": 0, "error": ""})
        w.writerow({"shift": "clean", "severity": 0, "image": "x.jpg", "valid": 0, "confidence": 0,
                    "shifts": 3, "dtheta": "", "dp": "", "failure": 1, "error": "no detection"})
    rows = load_rows([path])
    assert len(rows) == 40 and sum(r["wrong"] for r in rows) == 10
    res = reliability(rows, no_row=[0.05, 0.35])
    assert res["auc_right_over_wrong"] == 1.0
    t = {x["min_confidence"]: x for x in res["thresholds"]}
    assert t[0.2]["right_kept"] == 1.0 and t[0.2]["wrong_kept"] == 0.0 and t[0.2]["no_row_kept"] == 1
    write_report(res, rows, tmp_path / "rel", [0.05, 0.35])
    assert (tmp_path / "rel" / "reliability.png").stat().st_size > 0
    assert "| 0.2 | 100.0 % | 0.0 % |" in (tmp_path / "rel" / "reliability.md").read_text()
