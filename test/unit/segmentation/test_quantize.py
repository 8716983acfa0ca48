"""`croprow quantize`: the int8 model is a drop-in for the float one (same contract, metadata and
preprocessing) and finds the same rows on real CRDLD frames."""

import json

import pytest
from conftest import FIXTURES

from croprow_ros1.cli import main
from croprow_ros1.perception.imageio import list_images, read_color
from croprow_ros1.perception.pipeline import PerceptionConfig
from croprow_ros1.perception.scan import triangle_scan
from croprow_ros1.segmentation.infer import OnnxSegmenter, default_model
from croprow_ros1.segmentation.metadata import CONFIG_KEY
from croprow_ros1.segmentation.quantize import QUANT_KEY

onnx = pytest.importorskip("onnx")  # quantisation is an offline tool (training extras, Python 3.11)

IMAGES = FIXTURES / "crdld" / "image"
FLOAT = default_model().with_name("model.onnx")   # the trained network the int8 file comes from


@pytest.fixture(scope="module")
def int8(tmp_path_factory):
    out = tmp_path_factory.mktemp("q") / "model_int8.onnx"
    assert main(["quantize", "--model", str(FLOAT), "--images", str(IMAGES),
                 "--out", str(out), "--n", "8"]) == 0
    return out


def test_shipped_int8_model_records_its_source_and_calibration():
    rec = json.loads({p.key: p.value for p in onnx.load(str(default_model())).metadata_props}[QUANT_KEY])
    assert rec["source"] == "model.onnx" and rec["frames"] == 64
    assert rec["calibration"].endswith("crdld_v1/train/image")      # training frames, not val


def test_int8_model_keeps_the_contract_and_the_metadata(int8):
    f, q = OnnxSegmenter(FLOAT, threads=1), OnnxSegmenter(int8, threads=1)
    assert (q.input_size, q.output_size, q.norm, q.config) == (f.input_size, f.output_size, f.norm,
                                                              f.config)
    assert q.norm == "image"          # the shipped model's per-image colour standardisation
    props = {p.key: p.value for p in onnx.load(str(int8)).metadata_props}
    assert CONFIG_KEY in props
    rec = json.loads(props[QUANT_KEY])
    assert rec["frames"] == 8 and rec["source"] == FLOAT.name
    assert 0.0 < rec["mean_prob_diff"] < rec["max_prob_diff"] < 0.25
    assert int8.stat().st_size < 0.4 * FLOAT.stat().st_size


@pytest.mark.parametrize("which", ["made here", "shipped"])
def test_int8_model_finds_the_same_rows(int8, which):
    """The int8 model made from the fixtures, and the shipped default (calibrated on 64 CRDLD
    training frames), find the float model's rows on the fixture frames."""
    scan = PerceptionConfig().scan
    model = int8 if which == "made here" else default_model()
    assert which == "made here" or model.name == "model_int8.onnx"
    f, q = OnnxSegmenter(FLOAT, threads=1), OnnxSegmenter(model, threads=1)
    paths = list_images(IMAGES)
    assert len(paths) >= 8
    for p in paths:
        img = read_color(p)
        a, b = triangle_scan(f(img), scan), triangle_scan(q(img), scan)
        assert a.valid and b.valid, p.name
        assert abs(a.bottom_x - b.bottom_x) <= 3.0 and abs(a.anchor_x - b.anchor_x) <= 3.0, p.name
        assert abs(a.confidence - b.confidence) <= 0.1, p.name


def test_quantize_refuses_to_overwrite_its_source_and_empty_calibration(tmp_path, capsys):
    before = FLOAT.read_bytes()
    assert main(["quantize", "--model", str(FLOAT), "--images", str(IMAGES),
                 "--out", str(FLOAT)]) == 2
    assert "--out must differ" in capsys.readouterr().err
    assert FLOAT.read_bytes() == before
    (tmp_path / "empty").mkdir()
    assert main(["quantize", "--model", str(FLOAT), "--images", str(tmp_path / "empty"),
                 "--out", str(tmp_path / "q.onnx")]) == 2
    assert "no calibration images" in capsys.readouterr().err
    assert not (tmp_path / "q.onnx").exists()


def test_train_writes_the_float_and_the_int8_model_and_the_folder_opens_the_int8(tmp_path, crdld_dir,
                                                                                 capsys):
    from croprow_ros1.segmentation.infer import INT8_ONNX, load_segmenter

    out = tmp_path / "run"
    assert main(["train", "--data", str(crdld_dir), "--val", str(crdld_dir), "--out", str(out),
                 "--epochs", "1", "--batch-size", "4", "--width", "4", "--depth", "2",
                 "--input-size", "64", "--threads", "1"]) == 0
    assert (out / "model.onnx").is_file() and (out / INT8_ONNX).is_file()
    assert "quantized" in capsys.readouterr().out
    rec = json.loads({p.key: p.value for p in onnx.load(str(out / INT8_ONNX)).metadata_props}[QUANT_KEY])
    assert rec["calibration"] == str(crdld_dir / "image")
    assert load_segmenter(out).path == out / INT8_ONNX          # a model folder opens its int8 file
    (out / INT8_ONNX).unlink()
    assert load_segmenter(out).path == out / "model.onnx"       # ... or the float one without it
    assert load_segmenter(out, backend="torch").path == out / "model.pt"
