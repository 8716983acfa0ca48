"""The ONNX segmentation model is checked once at load: shapes, dtypes, batch, a finite probe."""

import numpy as np
import pytest

onnx = pytest.importorskip("onnx")
from onnx import TensorProto, helper  # noqa: E402

from croprow_ros1.segmentation.infer import OnnxSegmenter, load_segmenter  # noqa: E402


def _model(path, nodes, in_shape=("N", 3, 64, 64), in_type=TensorProto.FLOAT,
           out_shape=("N", 1, 64, 64), out_type=TensorProto.FLOAT, inits=()):
    graph = helper.make_graph(
        nodes, "m", [helper.make_tensor_value_info("image", in_type, list(in_shape))],
        [helper.make_tensor_value_info("prob", out_type, list(out_shape))],
        initializer=list(inits))
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return path


def _const(name, value):
    return helper.make_tensor(name, TensorProto.FLOAT, [], [value])


def _mean_sigmoid():
    """N x 3 x S x S -> N x 1 x S x S probabilities."""
    return [helper.make_node("ReduceMean", ["image"], ["m"], axes=[1], keepdims=1),
            helper.make_node("Sigmoid", ["m"], ["prob"])]


def test_a_model_that_fits_loads_and_segments(tmp_path):
    seg = OnnxSegmenter(_model(tmp_path / "ok.onnx", _mean_sigmoid()), threads=1)
    assert seg.input_size == 64 and seg.output_size == 64
    out = seg(np.full((100, 120, 3), 128, np.uint8))
    assert out.shape == (512, 512) and np.all((out >= 0) & (out <= 1))


def test_wrong_output_shape_fails_at_load(tmp_path):
    path = _model(tmp_path / "rgb_out.onnx", [helper.make_node("Sigmoid", ["image"], ["prob"])],
                  out_shape=("N", 3, 64, 64))
    with pytest.raises(ValueError, match=r"rgb_out\.onnx.*output shape"):
        OnnxSegmenter(path)


def test_output_shape_is_checked_by_the_probe_too(tmp_path):
    """A model that declares no output shape but returns 3 channels is caught by the probe."""
    path = _model(tmp_path / "undeclared.onnx", [helper.make_node("Sigmoid", ["image"], ["prob"])],
                  out_shape=(None, None, None, None))
    with pytest.raises(ValueError, match="output shape"):
        OnnxSegmenter(path)


def test_wrong_input_dtype_fails_at_load(tmp_path):
    nodes = [helper.make_node("Cast", ["image"], ["f"], to=TensorProto.FLOAT),
             helper.make_node("ReduceMean", ["f"], ["m"], axes=[1], keepdims=1),
             helper.make_node("Sigmoid", ["m"], ["prob"])]
    path = _model(tmp_path / "double.onnx", nodes, in_type=TensorProto.DOUBLE)
    with pytest.raises(ValueError, match="input dtype tensor\\(double\\)"):
        OnnxSegmenter(path)


def test_fixed_batch_of_two_fails_at_load(tmp_path):
    path = _model(tmp_path / "batch2.onnx", _mean_sigmoid(), in_shape=(2, 3, 64, 64),
                  out_shape=(2, 1, 64, 64))
    with pytest.raises(ValueError, match="batch fixed at 2"):
        load_segmenter(path)


def test_nan_output_fails_at_load(tmp_path):
    nodes = [helper.make_node("ReduceMean", ["image"], ["m"], axes=[1], keepdims=1),
             helper.make_node("Sub", ["m", "ten"], ["d"]),
             helper.make_node("Sqrt", ["d"], ["prob"])]     # sqrt(-10) = NaN
    path = _model(tmp_path / "nan.onnx", nodes, inits=[_const("ten", 10.0)])
    with pytest.raises(ValueError, match="non-finite"):
        OnnxSegmenter(path)


def test_logits_instead_of_probabilities_fail_at_load(tmp_path):
    nodes = [helper.make_node("ReduceMean", ["image"], ["m"], axes=[1], keepdims=1),
             helper.make_node("Add", ["m", "five"], ["prob"])]
    path = _model(tmp_path / "logits.onnx", nodes, inits=[_const("five", 5.0)])
    with pytest.raises(ValueError, match="probabilities in \\[0, 1\\]"):
        OnnxSegmenter(path)


def test_the_shipped_model_passes_the_check():
    seg = load_segmenter(threads=1)
    assert seg.input_size > 0 and seg.output_size > 0
