"""U-Net, pre/post-processing, training, ONNX export and both inference backends."""

import numpy as np
import pytest
import torch

from croprow_ros1.evaluation.ground_truth import central_row_from_label
from croprow_ros1.evaluation.metric import row_errors
from croprow_ros1.perception.imageio import list_images, read_color, read_gray
from croprow_ros1.segmentation.export import export_onnx
from croprow_ros1.segmentation.infer import DEFAULT_MODEL, OnnxSegmenter, TorchSegmenter, load_segmenter
from croprow_ros1.segmentation.model import UNet, UNetConfig
from croprow_ros1.segmentation.preprocess import check_image, postprocess, preprocess
from croprow_ros1.segmentation.train import TrainConfig, train

TINY = UNetConfig(base_width=4, depth=2, input_size=64, stem_stride=2)


@pytest.mark.parametrize("cfg,out", [(UNetConfig(), 128), (UNetConfig(base_width=8, stem_stride=1), 256),
                                     (TINY, 32)])
def test_unet_shapes(cfg, out):
    y = UNet(cfg).eval()(torch.zeros(2, 3, cfg.input_size, cfg.input_size))
    assert y.shape == (2, 1, out, out) and y.dtype == torch.float32
    assert cfg.output_size == out


def test_unet_config_validation():
    with pytest.raises(ValueError):
        UNetConfig(input_size=250)
    with pytest.raises(ValueError):
        UNetConfig(stem_stride=3)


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


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory, crdld_dir):
    out = tmp_path_factory.mktemp("tiny")
    cfg = TrainConfig(data=[str(crdld_dir)], val=str(crdld_dir), out=str(out), model=TINY, epochs=4,
                      batch_size=4, lr=1e-2, seed=1)
    result = train(cfg, log=lambda *_: None)
    return out, result


def test_training_loss_falls_and_checkpoints(tiny_model):
    out, result = tiny_model
    losses = [h["loss"] for h in result["history"]]
    assert losses[-1] < losses[0]
    assert (out / "model.pt").exists() and (out / "checkpoint.pt").exists()
    assert all("val_eps_paper" in h for h in result["history"])


def test_resume_continues_from_checkpoint(tiny_model, crdld_dir):
    out, _ = tiny_model
    cfg = TrainConfig(data=[str(crdld_dir)], val=str(crdld_dir), out=str(out), model=TINY, epochs=5,
                      batch_size=4, lr=1e-2, seed=1)
    resumed = train(cfg, resume=True, log=lambda *_: None)
    assert [h["epoch"] for h in resumed["history"]] == [1, 2, 3, 4, 5]


def test_onnx_and_torch_backends_agree(tiny_model, crdld_dir, tmp_path):
    out, _ = tiny_model
    onnx_path = export_onnx(out / "model.pt", tmp_path / "tiny.onnx")
    ort_seg, torch_seg = OnnxSegmenter(onnx_path), TorchSegmenter(out / "model.pt")
    assert ort_seg.input_size == torch_seg.input_size == 64
    assert ort_seg.config["base_width"] == 4
    for path in list_images(crdld_dir / "image")[:4]:
        bgr = read_color(path)
        a, b = ort_seg(bgr), torch_seg(bgr)
        assert a.shape == b.shape == (512, 512)
        np.testing.assert_allclose(a, b, atol=1e-4)
    with pytest.raises(ValueError, match="input shape"):
        ort_seg.infer(np.zeros((1, 3, 32, 32), np.float32))


def test_missing_and_corrupt_models(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        OnnxSegmenter(tmp_path / "none.onnx")
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not an onnx model")
    with pytest.raises(ValueError, match=r"bad\.onnx"):
        OnnxSegmenter(bad)
    bad_pt = tmp_path / "model.pt"
    bad_pt.write_bytes(b"garbage")
    with pytest.raises(ValueError, match=r"model\.pt"):
        TorchSegmenter(bad_pt)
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
