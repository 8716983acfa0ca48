"""The paper's proportional steering law (Sec. IV-D)."""

from __future__ import annotations

from ..perception.detection import RowDetection
from .params import PLawParams
from .twist import ZERO, Twist, safe_twist


class PaperPController:
    """omega = alpha * (w_theta * dtheta + w_offset * dP) at the constant forward speed ``v``.

    dtheta [rad] and dP [px] are the detection's ``heading_error_rad`` and ``lateral_offset_px``.
    An invalid or non-finite detection gives a zero twist; omega is clamped to the robot's limits.
    """

    def __init__(self, params: PLawParams | None = None):
        self.params = params or PLawParams()

    def omega(self, dtheta: float, dp: float) -> float:
        """Unclamped law [rad/s] (nan for a non-finite input)."""
        p = self.params
        return p.alpha * (p.w_theta * dtheta + p.w_offset * dp)

    def compute(self, det: RowDetection | None) -> Twist:
        if det is None or not det.valid:
            return ZERO
        try:
            dtheta, dp = float(det.heading_error_rad), float(det.lateral_offset_px)
        except (TypeError, ValueError):
            return ZERO
        # a non-finite dtheta or dP makes omega non-finite, which safe_twist turns into ZERO
        return safe_twist(self.params.v, self.omega(dtheta, dp), self.params.limits)

    __call__ = compute
