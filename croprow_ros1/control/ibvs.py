"""Python face of the ViSP row-following IBVS (the C++ pybind11 module ``croprow_visp_servo``)."""

from __future__ import annotations

import math
from dataclasses import replace

from ..perception.detection import RowDetection
from .params import CameraIntrinsics, IbvsParams
from .twist import ZERO, Twist, safe_twist


def load_visp_servo():
    """Import the C++ module, with a hint on how to build it when it is missing."""
    try:
        import croprow_visp_servo
    except ImportError as exc:  # pragma: no cover - depends on the build
        raise ImportError(
            "croprow_visp_servo (the ViSP IBVS module) is not importable: build the catkin "
            "workspace and `source .ws/devel/setup.bash` (needs libvisp-dev, pybind11-dev)"
        ) from exc
    return croprow_visp_servo


def to_cpp_params(params: IbvsParams, module=None):
    """The C++ ``IbvsParams`` of a Python ``IbvsParams``."""
    module = module or load_visp_servo()
    c = module.IbvsParams()
    cam, mount = params.camera, params.mounting
    c.fx, c.fy, c.cx, c.cy = cam.fx, cam.fy, cam.cx, cam.cy
    c.height, c.tilt, c.forward = mount.height, mount.tilt, mount.forward
    c.v, c.gain, c.w_x, c.w_theta, c.y_ref = (params.v, params.gain, params.w_x, params.w_theta,
                                              params.y_ref)
    c.max_v, c.max_omega = params.limits.max_v, params.limits.max_omega
    return c


class IbvsController:
    """Row detection -> twist with ViSP: v imposed, omega from the task Jacobian (see IbvsParams).

    ``diagnostics`` holds the last call's features, error, Jacobians and lateral rate.
    """

    def __init__(self, params: IbvsParams | None = None):
        self._module = load_visp_servo()
        self.diagnostics: dict = {}
        self.set_params(params or IbvsParams())

    def set_params(self, params: IbvsParams) -> None:
        """Rebuild the ViSP controller (raises ValueError on a geometry that cannot converge)."""
        self._impl = self._module.IbvsRowController(to_cpp_params(params, self._module))
        self.params = params

    def set_camera(self, camera: CameraIntrinsics) -> None:
        """New scan-space intrinsics (from ``camera_info``); a no-op when unchanged."""
        if camera != self.params.camera:
            self.set_params(replace(self.params, camera=camera))

    @property
    def nominal_lateral_rate(self) -> float:
        """a [1/m]: the lateral offset's closed-loop pole is -a*v."""
        return float(self._impl.nominal_lateral_rate())

    def compute_points(self, ax: float, ay: float, bx: float, by: float) -> Twist:
        try:
            pts = [float(c) for c in (ax, ay, bx, by)]
        except (TypeError, ValueError):
            self.diagnostics = {"valid": False, "reason": "non-numeric input"}
            return ZERO
        v, omega, self.diagnostics = self._impl.compute(*pts)
        if not self.diagnostics.get("valid", False):
            return ZERO
        return safe_twist(v, omega, self.params.limits)

    def compute(self, det: RowDetection | None) -> Twist:
        if det is None or not det.valid:
            self.diagnostics = {"valid": False, "reason": "no valid row"}
            return ZERO
        pts = (det.anchor_x, det.anchor_y, det.bottom_x, det.bottom_y)
        if not all(isinstance(c, (int, float)) and math.isfinite(c) for c in pts):
            self.diagnostics = {"valid": False, "reason": "non-finite row"}
            return ZERO
        return self.compute_points(*pts)

    __call__ = compute
