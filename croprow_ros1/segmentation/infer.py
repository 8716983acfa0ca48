"""Segmentation inference: ONNX Runtime (default, CPU) or the optional torch backend.

Both backends share ``preprocess``/``postprocess`` with training and return a 512x512 float32
probability mask for the scan.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from croprow_ros1.paths import (
    INT8_ONNX,  # re-exported: the int8 file name of a model folder
    default_model,  # re-exported: the model the project ships
)

from .preprocess import postprocess, preprocess


def __getattr__(name: str):
    # DEFAULT_MODEL is resolved on first use (rospkg / share directory), not at import.
    if name == "DEFAULT_MODEL":
        return default_model()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _dim_ok(dim, value: int) -> bool:
    """A fixed ONNX dimension equal to ``value``, or a symbolic one (str / None)."""
    return not isinstance(dim, int) or dim == value


def check_onnx_contract(session, path) -> tuple[str, int]:
    """The segmentation model contract, checked once at load: one float32 input N x 3 x S x S
    (batch symbolic or 1, S fixed), one float32 output N x 1 x S' x S'. Returns (input name, S);
    raises one ValueError naming the model and every problem found."""
    problems = []
    inputs, outputs = session.get_inputs(), session.get_outputs()
    name, size = "", 0
    if len(inputs) != 1:
        problems.append(f"{len(inputs)} inputs, expected 1")
    if inputs:
        inp = inputs[0]
        name, shape = inp.name, list(inp.shape)
        if inp.type != "tensor(float)":
            problems.append(f"input dtype {inp.type}, expected tensor(float) (float32)")
        if len(shape) != 4 or not _dim_ok(shape[1], 3) or not isinstance(shape[2], int) \
                or shape[2] != shape[3] or shape[2] < 1:
            problems.append(f"input shape {shape}, expected N x 3 x S x S with a fixed S")
        else:
            size = int(shape[2])
            if not _dim_ok(shape[0], 1):
                problems.append(f"input batch fixed at {shape[0]}, expected 1 or dynamic")
    if not outputs:
        problems.append("no output")
    else:
        out = outputs[0]
        shape = list(out.shape)
        if out.type != "tensor(float)":
            problems.append(f"output dtype {out.type}, expected tensor(float) (float32)")
        if len(shape) != 4 or not _dim_ok(shape[1], 1) or (
                isinstance(shape[2], int) and isinstance(shape[3], int) and shape[2] != shape[3]):
            problems.append(f"output shape {shape}, expected N x 1 x S' x S'")
    if problems:
        raise ValueError(f"ONNX model {path} does not fit the segmentation contract: "
                         + "; ".join(problems))
    return name, size


class OnnxSegmenter:
    """ONNX Runtime CPU inference with a fixed thread count; the model is checked once at load
    (``check_onnx_contract`` and a finite probe inference), so a wrong model fails at start with
    one clear ValueError instead of on every image."""

    backend = "onnx"

    def __init__(self, path: str | Path | None = None, threads: int = 2):
        # here, not at the top: the torch backend and the training tools import this module on
        # machines that may run without ONNX Runtime; a segmenter is made once per process
        import onnxruntime as ort

        from .metadata import CONFIG_KEY

        path = Path(path) if path is not None else default_model()
        if not path.is_file():
            raise FileNotFoundError(f"segmentation model not found: {path}")
        if threads < 1:
            raise ValueError(f"threads must be >= 1, got {threads}")
        so = ort.SessionOptions()
        so.intra_op_num_threads = threads
        so.inter_op_num_threads = 1
        so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        # No busy-waiting worker threads: on a shared CPU (the other nodes, a loaded robot PC)
        # spinning threads cost 2x CPU and wall time (measured: croprow bench --ros, README).
        so.add_session_config_entry("session.intra_op.allow_spinning", "0")
        so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        try:
            self.session = ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
        except Exception as exc:  # ORT raises its own exception types for corrupt files
            raise ValueError(f"cannot load ONNX model {path}: {exc}") from exc
        self.path = path
        self.input_name, self.input_size = check_onnx_contract(self.session, path)
        meta = self.session.get_modelmeta().custom_metadata_map
        self.config = json.loads(meta[CONFIG_KEY]) if CONFIG_KEY in meta else {}
        self.norm = self.config.get("norm", "fixed")  # models exported before the norm existed
        self.output_size = self._probe()

    def _probe(self) -> int:
        """One inference on a mid-grey image at load: the output must be 1 x 1 x S' x S' finite
        probabilities in [0, 1]; returns S'. Raises one ValueError naming the model otherwise."""
        x = np.zeros((1, 3, self.input_size, self.input_size), np.float32)
        try:
            out = self.session.run(None, {self.input_name: x})[0]
        except Exception as exc:  # ORT raises its own exception types
            raise ValueError(f"ONNX model {self.path}: the probe inference failed: {exc}") from None
        out = np.asarray(out)
        if out.ndim != 4 or out.shape[:2] != (1, 1) or out.shape[2] != out.shape[3]:
            raise ValueError(f"ONNX model {self.path}: output shape {out.shape} for one image, "
                             "expected 1 x 1 x S' x S' (a square probability map)")
        if out.dtype != np.float32:
            raise ValueError(f"ONNX model {self.path}: output dtype {out.dtype}, expected float32")
        if not np.all(np.isfinite(out)):
            raise ValueError(f"ONNX model {self.path}: the probe inference gave non-finite "
                             "values (NaN or inf)")
        if out.min() < -1e-6 or out.max() > 1.0 + 1e-6:
            raise ValueError(f"ONNX model {self.path}: outputs in [{out.min():.3g}, "
                             f"{out.max():.3g}], expected probabilities in [0, 1] (sigmoid "
                             "inside the model, as `croprow export` writes it)")
        return int(out.shape[2])

    def infer(self, x: np.ndarray) -> np.ndarray:
        """Network input (N x 3 x S x S float32) -> probabilities N x 1 x S' x S'."""
        if x.ndim != 4 or x.shape[1:] != (3, self.input_size, self.input_size):
            raise ValueError(f"input shape {x.shape} does not match the model's "
                             f"N x 3 x {self.input_size} x {self.input_size}")
        return self.session.run(None, {self.input_name: x.astype(np.float32, copy=False)})[0]

    def __call__(self, bgr: np.ndarray) -> np.ndarray:
        """BGR camera image -> 512x512 float32 crop-row probability mask."""
        return postprocess(self.infer(preprocess(bgr, self.input_size, self.norm)))


class TorchSegmenter:
    """The same network run by PyTorch from a training checkpoint (model.pt); needs torch."""

    backend = "torch"

    def __init__(self, path: str | Path, threads: int = 2):
        # torch is optional (training and this backend): the runtime never imports it
        import torch

        from .export import load_checkpoint

        torch.set_num_threads(threads)
        self.model, ck = load_checkpoint(path)
        self.input_size = self.model.config.input_size
        self.config = ck["config"]
        self.norm = self.model.config.norm
        self.path = Path(path)
        self._torch = torch

    def infer(self, x: np.ndarray) -> np.ndarray:
        if x.ndim != 4 or x.shape[1:] != (3, self.input_size, self.input_size):
            raise ValueError(f"input shape {x.shape} does not match the model's "
                             f"N x 3 x {self.input_size} x {self.input_size}")
        with self._torch.no_grad():
            return self._torch.sigmoid(self.model(self._torch.from_numpy(x))).numpy()

    def __call__(self, bgr: np.ndarray) -> np.ndarray:
        return postprocess(self.infer(preprocess(bgr, self.input_size, self.norm)))


def load_segmenter(path: str | Path | None = None, backend: str = "onnx", threads: int = 2):
    """Open a segmentation model: ``onnx`` reads X.onnx, ``torch`` reads model.pt.

    ``path`` may also be a model folder (models/NAME, a `croprow train` output) holding
    model_int8.onnx (``onnx`` takes it where it exists), model.onnx and model.pt.
    """
    if backend not in ("onnx", "torch"):
        raise ValueError(f"backend must be 'onnx' or 'torch', got {backend!r}")
    p = Path(path) if path is not None else default_model().parent
    if p.is_dir():
        if backend == "torch":
            p = p / "model.pt"
        else:
            p = p / INT8_ONNX if (p / INT8_ONNX).is_file() else p / "model.onnx"
    return OnnxSegmenter(p, threads) if backend == "onnx" else TorchSegmenter(p, threads)
