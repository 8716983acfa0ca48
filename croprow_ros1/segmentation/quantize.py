"""8-bit quantisation of the exported network (ONNX Runtime static quantisation, QDQ format).

The float model (``croprow export``) is calibrated on training frames, preprocessed exactly as at
inference (the model's own input size and colour normalisation), and written with int8 weights
(per output channel) and uint8 activations. On a CPU with 8-bit dot-product instructions (AVX-512
VNNI, AVX-VNNI, ARM dot-product) ONNX Runtime's int8 convolutions run about twice as fast as float
ones; the model stays a drop-in file for ``OnnxSegmenter`` (float32 input and output, the same
metadata), checked at load like any other. Offline tool: it needs the ``onnx`` package (training
requirements); the runtime loads the result with ONNX Runtime alone.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np

from ..perception.imageio import list_images, read_color
from .infer import OnnxSegmenter
from .preprocess import preprocess

#: metadata_props key of the quantisation record (source model, calibration frames, method).
QUANT_KEY = "croprow_quantization"


def calibration_inputs(seg: OnnxSegmenter, images: str | Path, n: int) -> list[np.ndarray]:
    """``n`` frames spread evenly over the sorted folder, as the model's network inputs."""
    paths = list_images(images)
    if not paths:
        raise FileNotFoundError(f"no calibration images in {images}")
    if n < 1:
        raise ValueError(f"calibration frames must be >= 1, got {n}")
    pick = np.linspace(0, len(paths) - 1, min(n, len(paths))).round().astype(int)
    return [preprocess(read_color(paths[i]), seg.input_size, seg.norm) for i in sorted(set(pick))]


def quantize_model(model: str | Path, images: str | Path, out: str | Path, n: int = 64) -> dict:
    """Write ``out``, the int8 version of the float ONNX ``model`` calibrated on ``n`` frames of
    ``images``; return the record (also stored in its metadata) with the largest and mean
    probability difference to the float model on the calibration frames."""
    import onnx  # offline only (training requirements); the runtime never imports this module
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    model, out = Path(model), Path(out)
    if model.resolve() == out.resolve():
        raise ValueError(f"quantize: --out must differ from the float model {model}")
    seg = OnnxSegmenter(model, threads=1)
    xs = calibration_inputs(seg, images, n)

    class _Frames(CalibrationDataReader):
        def __init__(self):
            self._it = iter(xs)

        def get_next(self):
            x = next(self._it, None)
            return None if x is None else {seg.input_name: x}

    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        pre = Path(tmp) / "pre.onnx"
        # shape inference and graph clean-up before quantisation (the symbolic pass cannot
        # resolve the dynamic batch of the Resize nodes; ONNX's own inference does)
        quant_pre_process(str(model), str(pre), skip_symbolic_shape=True)
        quantize_static(str(pre), str(out), _Frames(), quant_format=QuantFormat.QDQ, per_channel=True,
                        activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8)
    q = OnnxSegmenter(out, threads=1)   # the inference contract and the probe, as at start
    diffs = [np.abs(seg.infer(x) - q.infer(x)) for x in xs]
    record = {"source": model.name, "calibration": str(images), "frames": len(xs),
              "method": "onnxruntime quantize_static, QDQ, per-channel int8 weights, uint8 "
                        "activations, MinMax calibration",
              "max_prob_diff": float(max(d.max() for d in diffs)),
              "mean_prob_diff": float(np.mean([d.mean() for d in diffs]))}
    m = onnx.load(str(out))
    keep = [p for p in m.metadata_props if p.key != QUANT_KEY]
    del m.metadata_props[:]
    m.metadata_props.extend(keep)
    m.metadata_props.add(key=QUANT_KEY, value=json.dumps(record))
    onnx.save(m, str(out))
    return record
