"""Export a trained checkpoint (model.pt) to ONNX with the sigmoid and the input contract inside."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import torch

from .metadata import CONFIG_KEY
from .model import UNet, UNetConfig


class _WithSigmoid(torch.nn.Module):
    def __init__(self, net: torch.nn.Module):
        super().__init__()
        self.net = net

    def forward(self, x):
        return torch.sigmoid(self.net(x))


#: Parameters smaller than this are set to 0. Weight decay leaves many weights denormal
#: (< 1.2e-38), and denormal arithmetic made the trained network 3x slower on the CPU.
DENORMAL_FLUSH = 1e-20


def flush_denormals(model: torch.nn.Module) -> int:
    """Zero the parameters and buffers below DENORMAL_FLUSH in magnitude; return their count."""
    n = 0
    with torch.no_grad():
        for t in [*model.parameters(), *model.buffers()]:
            if t.is_floating_point():
                tiny = (t.abs() < DENORMAL_FLUSH) & (t != 0)
                n += int(tiny.sum())
                t[tiny] = 0.0
    return n


def load_checkpoint(path: str | Path) -> tuple[UNet, dict]:
    """Load a model.pt written by training; raise ValueError naming the problem when it is unusable."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"model checkpoint not found: {path}")
    try:
        ck = torch.load(path, map_location="cpu", weights_only=False)
        # checkpoints from before stem_kernel / norm existed
        config = {"stem_kernel": 3, "norm": "fixed", **ck["config"]}
        model = UNet(UNetConfig(**config))
        model.load_state_dict(ck["model"])
    except Exception as exc:  # corrupt file, wrong format, mismatched weights
        raise ValueError(f"cannot load model checkpoint {path}: {exc}") from exc
    flush_denormals(model)
    return model.eval(), ck


def export_onnx(checkpoint: str | Path, out: str | Path, opset: int = 17) -> Path:
    """Write ``out`` (.onnx): input ``image`` N x 3 x S x S float32, output ``prob`` N x 1 x S' x S'."""
    import onnx  # export only (training requirements): the torch backend loads checkpoints without it

    model, _ = load_checkpoint(checkpoint)
    cfg = model.config
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    x = torch.zeros(1, 3, cfg.input_size, cfg.input_size)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(_WithSigmoid(model), x, str(out), input_names=["image"], output_names=["prob"],
                          dynamic_axes={"image": {0: "batch"}, "prob": {0: "batch"}},
                          opset_version=opset, dynamo=False)
    proto = onnx.load(str(out))
    entry = proto.metadata_props.add()
    entry.key, entry.value = CONFIG_KEY, json.dumps(cfg.to_dict())
    onnx.save(proto, str(out))
    return out
