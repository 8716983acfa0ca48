"""Row-following control: the paper's P law, ViSP IBVS, the exit manoeuvre and the row-end state
machine with its watchdog. Pure Python (never imports rospy); the IBVS solve is in the C++ module
``croprow_visp_servo`` (src/visp_servo, built by catkin)."""

from __future__ import annotations

from .exit import ExitManoeuvre
from .params import (
    HUSKY_MAX_OMEGA,
    HUSKY_MAX_V,
    CameraIntrinsics,
    CameraMounting,
    ExitParams,
    IbvsParams,
    PLawParams,
    RobotLimits,
    StateMachineParams,
)
from .plaw import PaperPController
from .state_machine import RowState, RowStateMachine, Transition
from .twist import ZERO, Twist, safe_twist

#: steering laws: ViSP image-based visual servoing, the paper's proportional law.
LAWS = ("ibvs", "p")
#: older names still accepted: 'plaw' was the controller node's name of the P law.
LAW_ALIASES = {"plaw": "p"}


def law_name(law: str) -> str:
    """The canonical name of a steering law ('ibvs' or 'p'; 'plaw' is accepted for 'p')."""
    name = LAW_ALIASES.get(law, law)
    if name not in LAWS:
        raise ValueError(f"law must be one of {LAWS}, got {law!r}")
    return name


def IbvsController(params: IbvsParams | None = None):
    """The ViSP IBVS controller (imports the C++ module on first use)."""
    from .ibvs import IbvsController as _Impl
    return _Impl(params)


__all__ = [
    "HUSKY_MAX_OMEGA",
    "HUSKY_MAX_V",
    "LAWS",
    "LAW_ALIASES",
    "ZERO",
    "CameraIntrinsics",
    "CameraMounting",
    "ExitManoeuvre",
    "ExitParams",
    "IbvsController",
    "IbvsParams",
    "PLawParams",
    "PaperPController",
    "RobotLimits",
    "RowState",
    "RowStateMachine",
    "StateMachineParams",
    "Transition",
    "Twist",
    "law_name",
    "safe_twist",
]
