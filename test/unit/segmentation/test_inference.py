"""Runtime inference without torch: pre/post-processing, the ONNX backend, the shipped model."""

import numpy as np
import pytest

from croprow_ros1.evaluation.ground_truth import central_row_from_label
from croprow_ros1.evaluation.metric import row_errors
from croprow_ros1.perception.imageio import list_images, read_color, read_gray
from croprow_ros1.segmentation.infer import DEFAULT_MODEL, OnnxSegmenter, load_segmenter
from croprow_ros1.segmentation.preprocess import check_image, postprocess, preprocess


def test_pre_and_postprocessing_contracts(crdld_dir):
    bgr = read_color(next(iter(list_images(crdld_dir / "image"))))
    x = preprocess(bgr, 256)
    assert x.shape == (1, 3, 256, 256) and x.dtype == np.float32 and x.flags.c_contiguous
    assert -2.5 < x.min() < x.max() < 2.5
    p = postprocess(np.random.rand(1, 1, 128, 128).astype(np.float32))
    assert p.shape == (512, 512) and p.dtype == np.float32


@pytest.mark.parametrize("img,msg", [(np.zeros((64, 64), np.uint8), "grayscale"),
                                     (np.zeros((64, 64, 4), np.uint8), "RGBA"),
                                     (np.zeros((8, 8, 3), np.uint8), "too small"),
                                     (np.zeros((64, 64, 3), np.float32), "uint8")])
def test_bad_images_are_named(img, msg):
    with pytest.raises(ValueError, match=msg):
        check_image(img)


def test_missing_and_corrupt_models(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        OnnxSegmenter(tmp_path / "none.onnx")
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not an onnx model")
    with pytest.raises(ValueError, match=r"bad\.onnx"):
        OnnxSegmenter(bad)
    with pytest.raises(ValueError, match="backend"):
        load_segmenter(tmp_path, backend="tensorrt")


def test_shipped_model_finds_central_row(crdld_dir):
    """The committed model through the default perception on real CRDLD fixtures (which include
    hard frames: 0, 201 and 249 are among the 10 % worst of v1 val): near the label's central row."""
    from croprow_ros1.perception.pipeline import RowPerception

    assert DEFAULT_MODEL.exists(), f"shipped model missing: {DEFAULT_MODEL}"
    perception = RowPerception()
    errors = []
    for path in list_images(crdld_dir / "image"):
        gt = central_row_from_label(read_gray(crdld_dir / "label" / path.name))
        _, det = perception.detect_image(read_color(path))
        errors.append(row_errors(det, gt))
    dth, dp = np.array(errors).T
    assert np.isfinite(dth).all(), "the shipped model missed a row on a fixture image"
    assert dth.max() < 5.0 and dp.max() < 40.0
    assert np.median(dth) < 1.5 and np.median(dp) < 15.0
    assert (dp < 12).sum() >= 4
