"""Row-end state machine with the exit manoeuvre and a watchdog (pure, clock injected).

States and transitions (``now`` is any monotonic time in seconds, e.g. ROS time):

- WAITING   -> FOLLOWING  after ``acquire_frames`` consecutive good rows (valid, finite, confident)
- FOLLOWING -> EXITING    when the filtered EOR lies in the exit band (``eor_detected`` set) for
                          ``exit_confirm_frames`` rows; omega_EOR and v are the follow command then
- EXITING   -> HALTED     ``exit.duration`` (T_e) after the exit started (stopped time excluded)
- WAITING, FOLLOWING, EXITING -> SAFE_STOP
                          no CropRow for ``row_timeout``; while FOLLOWING also no good row for
                          ``invalid_grace`` or no follow twist for ``follow_timeout``
- SAFE_STOP -> the state it interrupted, once input is good again (``recover_frames`` good rows to
               resume FOLLOWING, any CropRow to resume WAITING or EXITING, whose clock was paused)
- any       -> WAITING    on ``reset()`` (for the next row) or when the clock jumps back

Outputs: zero twist in WAITING, HALTED and SAFE_STOP; the latest follow twist in FOLLOWING (held
through dropouts shorter than ``invalid_grace``); omega_EOR exp(-lambda t) at the follow speed in
EXITING. Every output is finite and clamped to the limits. Call ``command(now)`` at ``rate_hz``.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ..perception.detection import RowDetection
from .exit import ExitManoeuvre, HeadingHoldExit, circular_mean
from .params import StateMachineParams
from .twist import ZERO, Twist, safe_twist


class RowState(str, enum.Enum):  # enum.StrEnum is 3.11+; the runtime supports Python 3.8
    WAITING = "WAITING"
    FOLLOWING = "FOLLOWING"
    EXITING = "EXITING"
    HALTED = "HALTED"
    SAFE_STOP = "SAFE_STOP"

    def __str__(self) -> str:  # as StrEnum: str(RowState.X) == "X"
        return self.value

    __format__ = str.__format__


class Transition(NamedTuple):
    time: float
    source: RowState
    target: RowState
    reason: str


def _flag(x) -> bool:
    return x is True or (isinstance(x, np.bool_) and bool(x))


def _num(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


class RowStateMachine:
    """Row-end state machine; ``controller`` (RowDetection -> Twist) computes the follow twist
    from each good row, otherwise feed follow twists with ``on_follow``."""

    def __init__(self, params: StateMachineParams | None = None,
                 controller: Callable[[RowDetection], Twist] | None = None):
        self.params = params or StateMachineParams()
        self.controller = controller
        self.transitions: deque[Transition] = deque(maxlen=200)
        self._now = -math.inf
        self.reset()

    # -- inputs -------------------------------------------------------------------------------

    def reset(self, now: float | None = None, reason: str = "reset") -> None:
        """Back to WAITING (for the next row): forgets rows, follow twist and exit."""
        if now is not None and math.isfinite(_num(now)):
            self._now = float(now)
        prev = getattr(self, "_state", None)
        self._state = RowState.WAITING
        if prev is not None and prev != RowState.WAITING:
            self._log(prev, RowState.WAITING, reason)
        self._resume = RowState.WAITING
        self._last_row = -math.inf
        self._seen_row = False
        self._bad_since: float | None = None
        self._good_streak = 0
        self._eor_streak = 0
        self._follow = ZERO
        self._follow_time = -math.inf
        self._follow_hist: deque[tuple[float, float]] = deque(maxlen=2000)
        self._following_since = -math.inf
        self._exit: ExitManoeuvre | None = None
        self._exit_elapsed = 0.0
        self._exit_resumed = math.nan
        self._odom_pose: tuple[float, float, float, float] | None = None  # (time, x, y, yaw)
        self._yaw_hist: deque[tuple[float, float]] = deque(maxlen=2000)  # FOLLOWING odom yaw

    def on_odom(self, x: float, y: float, now: float, yaw: float | None = None) -> None:
        """Wheel odometry at ``now``: base_link (x, y) [m] and ``yaw`` [rad] in the odom frame.
        While FOLLOWING the yaw is kept for the heading-hold exit (``exit.mode`` "hold")."""
        if not self._tick(now):
            return
        vals = (_num(x), _num(y), _num(yaw) if yaw is not None else math.nan)
        if not all(math.isfinite(v) for v in vals):
            self._odom_pose = None
            return
        self._odom_pose = (self._now, *vals)
        if self._state == RowState.FOLLOWING:
            self._yaw_hist.append((self._now, vals[2]))

    def odom_yaw(self) -> float | None:
        """The odometry yaw when fresh (at most ``follow_timeout`` old), else None."""
        o = self._odom_pose
        if o is None or self._now - o[0] > self.params.follow_timeout:
            return None
        return o[3]

    def on_row(self, det: RowDetection | None, now: float) -> RowState:
        """A CropRow arrived at ``now`` (``None``: a message that could not be decoded)."""
        if not self._tick(now):
            return self._state
        self._last_row = self._now
        self._seen_row = True
        good = self.is_good(det)
        if good:
            self._good_streak += 1
            self._bad_since = None
            if self.controller is not None:
                try:
                    v, omega = self.controller(det)
                except Exception:  # a controller failure must never reach the wheels
                    v, omega = math.nan, math.nan
                self._set_follow(v, omega)
        else:
            self._good_streak = 0
            if self._bad_since is None:
                self._bad_since = self._now
        self._eor_streak = self._eor_streak + 1 if self.eor_in_band(det) else 0

        p = self.params
        if self._state == RowState.WAITING and self._good_streak >= p.acquire_frames:
            self._following_since = self._now
            self._go(RowState.FOLLOWING, "row acquired")
        elif self._state == RowState.FOLLOWING and self._eor_streak >= p.exit_confirm_frames:
            self._start_exit()
        elif self._state == RowState.SAFE_STOP:
            if self._resume == RowState.FOLLOWING:
                if self._good_streak >= p.recover_frames:
                    self._following_since = self._now
                    self._go(RowState.FOLLOWING, "good rows again")
            elif self._resume == RowState.EXITING:
                self._exit_resumed = self._now
                self._go(RowState.EXITING, "crop_row again")
            else:
                self._go(RowState.WAITING, "crop_row again")
        self._watchdog()
        return self._state

    def on_follow(self, v: float, omega: float, now: float) -> None:
        """A follow twist (the controller's ``cmd_vel_follow``) arrived at ``now``."""
        if self._tick(now):
            self._set_follow(v, omega)

    def update(self, det: RowDetection | None, now: float) -> RowState:
        """One tick: ``det`` is the CropRow received since the last tick, or None if none came."""
        if det is not None:
            return self.on_row(det, now)
        if self._tick(now):
            self._watchdog()
        return self._state

    def command(self, now: float) -> Twist:
        """The twist to publish at ``now`` (call at ``params.rate_hz``); runs the timers first."""
        if not self._tick(now):
            return ZERO
        self._watchdog()
        limits = self.params.limits
        if self._state == RowState.FOLLOWING:
            if self._follow_time < self._following_since:
                return ZERO  # no follow twist since (re)acquiring the row
            return safe_twist(*self._follow, limits)
        if self._state == RowState.EXITING and self._exit is not None:
            if isinstance(self._exit, HeadingHoldExit):
                return self._exit.command(self.exit_elapsed, self.odom_yaw())
            return self._exit.command(self.exit_elapsed)
        return ZERO

    # -- queries ------------------------------------------------------------------------------

    @property
    def state(self) -> RowState:
        return self._state

    @property
    def reason(self) -> str:
        """Why the machine is in its state (the last transition's reason)."""
        return self.transitions[-1].reason if self.transitions else "start"

    @property
    def exit_elapsed(self) -> float:
        """Time spent EXITING [s] (pauses in SAFE_STOP excluded)."""
        if self._state == RowState.EXITING and math.isfinite(self._exit_resumed):
            return self._exit_elapsed + max(0.0, self._now - self._exit_resumed)
        return self._exit_elapsed

    @property
    def exit_start_command(self) -> Twist | None:
        """(v, omega_EOR) of the current or last exit manoeuvre."""
        return None if self._exit is None else Twist(self._exit.v, self._exit.omega_eor)

    def is_good(self, det: RowDetection | None) -> bool:
        """A row to follow: valid, finite, confidence >= ``min_confidence``."""
        if det is None or not _flag(getattr(det, "valid", False)):
            return False
        values = [_num(getattr(det, k, math.nan)) for k in
                  ("anchor_x", "anchor_y", "bottom_x", "bottom_y", "theta_rad", "offset_px")]
        conf = _num(getattr(det, "confidence", math.nan))
        return all(math.isfinite(x) for x in values) and conf >= self.params.min_confidence

    def eor_in_band(self, det: RowDetection | None) -> bool:
        """The filtered end of row has come down into the exit band: the detector's
        ``eor_detected`` (the band is the end-of-row filter's, ``EorParams``), with a finite
        ``eor_filtered`` behind it."""
        if det is None or not _flag(getattr(det, "eor_detected", False)):
            return False
        return math.isfinite(_num(getattr(det, "eor_filtered", math.nan)))

    # -- internals ----------------------------------------------------------------------------

    def _tick(self, now: float) -> bool:
        now = _num(now)
        if not math.isfinite(now):
            return False
        if now < self._now - 1e-6:
            self._now = now
            self.reset(now, "clock jumped back")
        self._now = max(self._now, now)
        return True

    def _set_follow(self, v: float, omega: float) -> None:
        self._follow = safe_twist(v, omega, self.params.limits)
        self._follow_time = self._now
        self._follow_hist.append((self._now, self._follow.omega))

    def _start_exit(self) -> None:
        v, omega = self._follow
        window = self.params.eor_omega_window
        if window > 0.0:
            recent = [w for t, w in self._follow_hist if t >= self._now - window]
            omega = sum(recent) / len(recent) if recent else omega
        hold = self._hold_heading(window)
        if hold is not None:
            self._exit = HeadingHoldExit(v, hold, self.params.exit, self.params.limits)
            reason = f"end of row (holding heading {math.degrees(hold):+.2f} deg on odometry)"
        else:
            self._exit = ExitManoeuvre(v, omega, self.params.exit, self.params.limits)
            reason = f"end of row (omega_EOR={omega:+.3f} rad/s)"
        self._exit_elapsed = 0.0
        self._exit_resumed = self._now
        self._go(RowState.EXITING, reason)

    def _hold_heading(self, window: float) -> float | None:
        """The row's heading in the odom frame for the hold exit: the mean odometry yaw over the
        last ``window`` (at least 0.5 s) of following; None without fresh odometry."""
        if self.params.exit.mode != "hold" or self.odom_yaw() is None:
            return None
        w = max(0.5, window)
        recent = [yaw for t, yaw in self._yaw_hist if t >= self._now - w]
        return circular_mean(recent) if len(recent) >= 3 else None

    def _watchdog(self) -> None:
        p, now, state = self.params, self._now, self._state
        if state == RowState.EXITING and self.exit_elapsed >= p.exit.duration:
            self._pause_exit()
            self._go(RowState.HALTED, "exit manoeuvre done")
            return
        if state not in (RowState.WAITING, RowState.FOLLOWING, RowState.EXITING):
            return
        if state == RowState.WAITING and not self._seen_row:
            return
        if now - self._last_row > p.row_timeout:
            self._safe_stop(f"no crop_row for {p.row_timeout:g} s", self._last_row + p.row_timeout)
        elif state == RowState.FOLLOWING:
            if self._bad_since is not None and now - self._bad_since > p.invalid_grace:
                self._safe_stop(f"no good row for {p.invalid_grace:g} s")
            elif (self.controller is None
                  and now - max(self._follow_time, self._following_since) > p.follow_timeout):
                self._safe_stop(f"no follow twist for {p.follow_timeout:g} s")

    def _pause_exit(self, at: float | None = None) -> None:
        """Stop the exit clock at ``at`` (default now)."""
        if math.isfinite(self._exit_resumed):
            at = self._now if at is None else min(self._now, at)
            self._exit_elapsed += max(0.0, at - self._exit_resumed)
        self._exit_resumed = math.nan

    def _safe_stop(self, reason: str, since: float | None = None) -> None:
        if self._state == RowState.EXITING:
            self._pause_exit(since)
        self._resume = self._state
        self._good_streak = 0
        self._go(RowState.SAFE_STOP, reason)

    def _go(self, target: RowState, reason: str) -> None:
        if target != self._state:
            self._log(self._state, target, reason)
            self._state = target

    def _log(self, source: RowState, target: RowState, reason: str) -> None:
        self.transitions.append(Transition(self._now, source, target, reason))
