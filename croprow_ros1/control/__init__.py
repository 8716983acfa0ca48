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


def IbvsController(params: IbvsParams | None = None):
    """The ViSP IBVS controller (imports the C++ module on first use)."""
    from .ibvs import IbvsController as _Impl
    return _Impl(params)


__all__ = [
    "HUSKY_MAX_OMEGA",
    "HUSKY_MAX_V",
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
    "safe_twist",
]
