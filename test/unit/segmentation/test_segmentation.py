"""U-Net, training, ONNX export and the torch backend (needs torch: training extras, Python 3.11).
The torch-free runtime inference tests are in test_inference.py (they run under Python 3.8 too)."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from croprow_ros1.perception.imageio import list_images, read_color  # noqa: E402
from croprow_ros1.segmentation.export import export_onnx  # noqa: E402
from croprow_ros1.segmentation.infer import OnnxSegmenter, TorchSegmenter  # noqa: E402
from croprow_ros1.segmentation.model import UNet, UNetConfig  # noqa: E402
from croprow_ros1.segmentation.train import TrainConfig, train  # noqa: E402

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


def test_keep_epochs_saves_every_epoch_and_select_picks_by_eps_fixed(tmp_path, crdld_dir):
    from croprow_ros1.segmentation.export import load_checkpoint

    cfg = TrainConfig(data=[str(crdld_dir)], val=str(crdld_dir), out=str(tmp_path), model=TINY, epochs=3,
                      batch_size=4, lr=1e-2, seed=1, keep_epochs=True)
    result = train(cfg, log=lambda *_: None)
    for e in (1, 2, 3):
        model, _ = load_checkpoint(tmp_path / f"epoch_{e}.pt")
        assert model.config == TINY
    assert result["select"] == "eps_fixed"
    best = max(result["history"], key=lambda r: r["val_eps_fixed"])
    assert torch.load(tmp_path / "model.pt", weights_only=False)["epoch"] == best["epoch"]
    with pytest.raises(ValueError):
        train(TrainConfig(data=[str(crdld_dir)], val=str(crdld_dir), out=str(tmp_path), model=TINY,
                          select="iou"), log=lambda *_: None)


def test_train_cli_camera_augmentation_options():
    from croprow_ros1.cli import _augment_params, build_parser
    from croprow_ros1.segmentation.dataset import AugmentParams

    base = ["train", "--data", "d", "--val", "v", "--out", "o"]
    assert _augment_params(build_parser().parse_args(base)) == AugmentParams()
    a = build_parser().parse_args([*base, "--aug-camera", "0.6", "--aug-height-range", "0.55", "1.6",
                                          "--aug-max-tilt", "12", "--aug-max-roll", "5"])
    p = _augment_params(a)
    assert (p.camera, p.height_range, p.max_tilt_deg, p.max_roll_deg) == (0.6, (0.55, 1.6), 12.0, 5.0)
    assert p.jpeg == AugmentParams().jpeg
    assert p.min_camera_zoom == 0.0
    zoomed = _augment_params(build_parser().parse_args([*base, "--aug-min-zoom", "0.35"]))
    assert zoomed.min_camera_zoom == 0.35
    with pytest.raises(SystemExit):
        _augment_params(build_parser().parse_args([*base, "--aug-min-zoom", "1.0"]))
    with pytest.raises(SystemExit):
        _augment_params(build_parser().parse_args([*base, "--aug-height-range", "1.2", "1.6"]))
    assert _augment_params(build_parser().parse_args([*base, "--aug-row-end", "0.25"])).row_end == 0.25
    with pytest.raises(SystemExit):
        _augment_params(build_parser().parse_args([*base, "--aug-row-end", "1.5"]))
    p = _augment_params(build_parser().parse_args([*base, "--aug-jpeg", "0.5", "--aug-jpeg-quality", "4",
                                                   "60", "--aug-jpeg-scale", "3", "--aug-resolution", "0.4"]))
    assert (p.jpeg, p.jpeg_quality, p.jpeg_scale_max, p.resolution) == (0.5, (4, 60), 3.0, 0.4)
    assert AugmentParams().sensor == 0.0
    assert _augment_params(build_parser().parse_args([*base, "--aug-sensor", "0.3"])).sensor == 0.3
    for bad in (["--aug-sensor", "1.1"], ["--aug-jpeg", "1.2"],
                ["--aug-jpeg-quality", "50", "20"], ["--aug-jpeg-quality", "0", "20"],
                ["--aug-jpeg-scale", "0.5"], ["--aug-resolution", "-0.1"], ["--aug-sensor", "-0.2"]):
        with pytest.raises(SystemExit):
            _augment_params(build_parser().parse_args([*base, *bad]))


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


def test_corrupt_torch_checkpoint_is_named(tmp_path):
    bad_pt = tmp_path / "model.pt"
    bad_pt.write_bytes(b"garbage")
    with pytest.raises(ValueError, match=r"model\.pt"):
        TorchSegmenter(bad_pt)
