"""control/ibvs.py, the Python face of the ViSP IBVS, by its rules: what the controller says
about the last call (``diagnostics``, which the controller node turns into its "last problem"
on /diagnostics: test/unit/nodes/test_controller_ibvs_problem.py), its zero twist for rows
that are no rows, parameters built without a module at hand, and the build hint when the C++
module is missing. The law itself is checked against numpy in test_ibvs.py."""

import math
import sys

import pytest

from croprow_ros1.control import IbvsParams
from croprow_ros1.perception.detection import RowDetection

ROW = RowDetection.from_points(280.0, 0.0, 330.0, 511.0, confidence=0.6)


@pytest.fixture
def ctrl(visp):
    from croprow_ros1.control.ibvs import IbvsController
    return IbvsController(IbvsParams())


def _good_call(ctrl):
    cmd = ctrl.compute(ROW)
    assert ctrl.diagnostics["valid"] is True and cmd.omega != 0.0
    return cmd


def test_no_call_yet_no_diagnostics(ctrl):
    assert ctrl.diagnostics == {}


@pytest.mark.parametrize("det", [None, RowDetection.invalid()])
def test_no_row_is_said_and_gives_zero(ctrl, det):
    _good_call(ctrl)  # a good call before: its diagnostics must not linger
    assert tuple(ctrl.compute(det)) == (0.0, 0.0)
    assert ctrl.diagnostics == {"valid": False, "reason": "no valid row"}


@pytest.mark.parametrize("field, value", [("anchor_x", math.nan), ("bottom_y", math.inf),
                                          ("bottom_x", "300"), ("anchor_y", None)])
def test_a_valid_row_with_a_bad_coordinate_is_a_non_finite_row(ctrl, field, value):
    _good_call(ctrl)
    det = RowDetection.from_points(280.0, 0.0, 330.0, 511.0, confidence=0.6)
    setattr(det, field, value)
    assert tuple(ctrl.compute(det)) == (0.0, 0.0)
    assert ctrl.diagnostics == {"valid": False, "reason": "non-finite row"}


@pytest.mark.parametrize("pts", [("a", 0.0, 1.0, 511.0), (280.0, None, 330.0, 511.0),
                                 (280.0, 0.0, [1.0], 511.0)])
def test_non_numeric_points_are_said_and_give_zero(ctrl, pts):
    _good_call(ctrl)
    assert tuple(ctrl.compute_points(*pts)) == (0.0, 0.0)
    assert ctrl.diagnostics == {"valid": False, "reason": "non-numeric input"}
    # numeric strings are numbers: the same twist as the floats
    assert ctrl.compute_points("280", "0", "330", "511") == ctrl.compute(ROW)


def test_cpp_params_without_a_module_given(visp):
    from croprow_ros1.control.ibvs import to_cpp_params
    p = IbvsParams(v=0.3, gain=3.0, w_x=0.7, w_theta=0.2, y_ref=400.0)
    c = to_cpp_params(p)  # loads the module itself
    assert isinstance(c, visp.IbvsParams)
    assert (c.v, c.gain, c.w_x, c.w_theta, c.y_ref) == (0.3, 3.0, 0.7, 0.2, 400.0)
    assert (c.fx, c.cy, c.tilt, c.max_omega) == (p.camera.fx, p.camera.cy, p.mounting.tilt,
                                                 p.limits.max_omega)


def test_missing_module_says_how_to_build_it(monkeypatch):
    from croprow_ros1.control import ibvs
    monkeypatch.setitem(sys.modules, "croprow_visp_servo", None)  # import fails
    with pytest.raises(ImportError) as exc:
        ibvs.load_visp_servo()
    text = str(exc.value)
    for hint in ("croprow_visp_servo", "ViSP IBVS", "build the catkin workspace",
                 "source .ws/devel/setup.bash", "libvisp-dev", "pybind11-dev"):
        assert hint in text
    with pytest.raises(ImportError, match="build the catkin workspace"):
        ibvs.IbvsController(IbvsParams())
