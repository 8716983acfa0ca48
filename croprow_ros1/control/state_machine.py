"""Row-end state machine with the exit manoeuvre and a watchdog (pure, clock injected).

Times: ``now`` is the ROS time [s] (sim time under /use_sim_time), ``stamp`` the CropRow's image
stamp on the same clock (None: taken as ``now``, for callers without stamps).

A row is *fresh* when |now - stamp| <= ``max_age`` on arrival, and *good* when it is fresh,
valid, finite, not from the scan's fallback anchor (``shifts`` = 3: every anchor band failed)
and ``confidence >= min_confidence`` (a shifted row, its end in view, down to
``end_min_confidence`` within ``end_approach`` of the last good full-length row, or of the
last good row at ``min_confidence`` when it continues the previous good row within
``end_gate_px``: a camera that sees the row's end from the start). The *share*
is the fraction of good rows among the CropRows that arrived in the last ``good_window`` s.

- WAITING   -> FOLLOWING  ``acquire_frames`` consecutive good rows and share >= ``stop_share``
- FOLLOWING -> EXITING    ``exit_confirm_frames`` consecutive fresh rows with the filtered EOR in
                          the exit band (``eor_detected`` set, shifts >= 1), and a good row with
                          the end in view (shifts >= 1) within ``end_hold``, fewer than
                          ``abort_frames`` good full-length rows since (one such row amid the
                          row's end is no row going on); omega_EOR and v
                          are the follow command then. The scan reaches the band [2h, 3h] when
                          every anchor band fails (shifts 3): such *end-of-row frames* right
                          after good rows with the end in view (the same test) hold the follow
                          twist up to ``end_hold`` and do not count in the share, while the end
                          of row is confirmed
- EXITING   -> FOLLOWING  ``abort_frames`` consecutive good full-length rows (shifts 0: the
                          anchor band at the image top finds the row): the rows continue ahead,
                          the end of row was false (a gap); only until the camera's nearest
                          ground (the image's bottom edge) reaches the row's end measured at
                          the exit's start (``abort_limit``: a gap shorter than the look-ahead
                          shows its rows in the top band from the exit's start); rows first
                          seen with the whole view past it are the headland's (weeds, false
                          detections on bare soil) and the exit goes on
- EXITING   -> HALTED     ``exit.distance`` travelled (wheel odometry while it is fresh, else
                          v*t of the commands) or ``exit.duration`` elapsed (stopped time excluded),
                          after the field plan's last row (``turn.rows``), or when no headland
                          turn fits or no fresh odometry is there to drive one (the reason says)
- EXITING   -> TURNING    the same, with rows of the plan left: the headland turn
                          (``control.headland_turn``) planned from the odometry pose, the row's
                          heading held in the exit and the row step of this turn
                          (``turn.row_step``, alternating sides by default), driven closed-loop
                          on wheel odometry
- TURNING   -> ACQUIRING  the turn's last segment done: the robot faces the target row in the
                          headland. ACQUIRING stands up to ALIGN_LOOK_S reading the rows'
                          direction (any good rows), turns on the spot onto it and lays the
                          approach line along it (``RowReacquisition``), then drives slowly
                          (``turn.acquire_speed``) along the
                          target row's line on odometry until ``acquire_frames`` consecutive
                          good rows *consistent* with the target row (bottom point near the
                          image centre, angle small: a neighbour would lie about one spacing
                          off), then steers by the follow twist at that speed
- ACQUIRING -> FOLLOWING  consistent rows, aligned: the row line on the ground (``mounting``,
                          ``camera``) within ``turn.entry_max_lateral`` of base_link and
                          ``turn.entry_max_heading_deg`` of the robot's heading: the next row;
                          after a bent row's exit also when aligned once read as bent as that
                          row (``_next_row_curvature``, ``bent_row_reading``: the scan's
                          straight line of a bent row is a chord beside the robot)
- TURNING, ACQUIRING -> HALTED
                          the turn not done in ``turn.timeout``; no consistent, aligned row within
                          ``turn.acquire_distance``; odometry more than ``turn.max_odom_error``
                          spacings off the target row line (each with its reason)
- WAITING, FOLLOWING, EXITING, TURNING, ACQUIRING -> SAFE_STOP
                          no fresh CropRow for ``row_timeout`` (by image stamp); TURNING and
                          ACQUIRING also without fresh odometry (``odom_timeout``); while
                          FOLLOWING also no good row for ``invalid_grace``, a share below
                          ``stop_share`` or (external follow) no follow twist for
                          ``follow_timeout``
- SAFE_STOP -> FOLLOWING  ``recover_frames`` consecutive good rows and share >= ``stop_share``
               (also after an exit interrupted while the camera still saw the row: an exit is
               never resumed blind, and an invalid CropRow resumes nothing; one interrupted with
               the camera's view past the row's end, ``past_row_end``, resumes nothing until
               ``reset()``); -> WAITING on a
               fresh CropRow if it interrupted WAITING;
               -> TURNING / ACQUIRING (the interrupted one: its plan is in the odometry frame)
               after ``recover_frames`` consecutive fresh CropRows with fresh odometry
- any       -> WAITING    on ``reset()`` (for the next row) or when the clock jumps back

Outputs: zero twist in HALTED and SAFE_STOP, and in WAITING except the acquisition turn-in (a
good row seen but not confirmed: a turn on the spot towards its direction on odometry, at most
``acquire_turn_deg``; ``_turn_in_command``); in FOLLOWING the latest follow twist scaled
by the share (1 at ``full_share``, 0 at ``stop_share``: same path, slower); in EXITING at the
follow speed the row line fitted at the exit's start tracked on odometry (``exit.mode`` line:
the good rows of the last ``exit.line_distance`` put on the ground with the camera geometry and
placed by odometry; a doubtful line falls back to the hold), the heading held on odometry (hold)
or omega_EOR exp(-lambda t) (decay, and whenever no fresh odometry is there). Every output is
finite and clamped to the limits.
Call ``command(now)`` at ``rate_hz``.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from .. import SCAN_SIZE
from ..perception.detection import RowDetection
from .exit import (
    ExitManoeuvre,
    HeadingHoldExit,
    RowLine,
    RowLineExit,
    circular_mean,
    row_end_ahead,
)
from .ground import pixel_to_ground
from .headland_turn import (
    TurnPlan,
    TurnTracker,
    body_corners,
    headland_limit,
    plan_turn,
    row_in_base_link,
)
from .params import CameraIntrinsics, CameraMounting, StateMachineParams
from .reacquisition import RowReacquisition, next_row_curvature
from .row_jump import RowJumpGuard
from .row_memory import FollowedRowMemory
from .turn_in import AcquisitionTurnIn
from .twist import ZERO, Twist, safe_twist

#: ``shifts`` of a row from the scan's fallback anchor (every anchor band failed); never good.
FALLBACK_SHIFTS = 3

#: [s] a time at most this far behind the newest one is not a clock that jumped back (a bag
#: looped, a simulator restarted: seconds) but the node's callbacks, each of which reads the
#: clock before it waits for the machine's lock, arriving out of order: the newest time stays.
#: (a clock step back of this kind reset the robot to WAITING mid-row in a sim_field rostest run)
CLOCK_JITTER = 0.25


class RowState(str, enum.Enum):  # enum.StrEnum is 3.11+; the runtime supports Python 3.8
    WAITING = "WAITING"
    FOLLOWING = "FOLLOWING"
    EXITING = "EXITING"
    HALTED = "HALTED"
    SAFE_STOP = "SAFE_STOP"
    TURNING = "TURNING"
    ACQUIRING = "ACQUIRING"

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
    except (TypeError, ValueError, OverflowError):
        return math.nan


def _line_xs(det) -> tuple[float, float] | None:
    """A row's x [px] at the image's middle and bottom rows (its line through the anchor and
    the bottom point); None when not finite."""
    ax, ay, bx, by = (_num(getattr(det, k, math.nan))
                      for k in ("anchor_x", "anchor_y", "bottom_x", "bottom_y"))
    h = _num(getattr(det, "height", SCAN_SIZE))
    if not all(math.isfinite(v) for v in (ax, ay, bx, by, h)) or abs(by - ay) < 1.0:
        return None
    mid = (h - 1.0) / 2.0
    return ax + (bx - ax) * (mid - ay) / (by - ay), bx + (bx - ax) * (h - 1.0 - by) / (by - ay)


class RowStateMachine:
    """Row-end state machine; ``controller`` (RowDetection -> Twist) computes the follow twist
    from each good row, otherwise feed follow twists with ``on_follow``. ``mounting`` and
    ``camera`` (scan-space intrinsics; defaults: the nominal D435i on the default mast, as the
    IBVS law's) put the rows on the ground for the line exit (``exit.mode`` "line")."""

    def __init__(self, params: StateMachineParams | None = None,
                 controller: Callable[[RowDetection], Twist] | None = None,
                 mounting: CameraMounting | None = None, camera: CameraIntrinsics | None = None):
        self.params = params or StateMachineParams()
        self.controller = controller
        self.mounting = mounting or CameraMounting()
        self.camera = camera or CameraIntrinsics.d435i_640x480()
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
        self._last_row = -math.inf        # newest fresh CropRow [stamp]
        self._last_good = -math.inf       # newest good row [stamp]
        self._last_end_good = -math.inf   # newest good row with the end in view (shifts >= 1)
        self._full_since_end = 0          # good full-length rows (shifts 0) since that one
        self._last_full = -math.inf       # newest good full-length row (shifts 0) [stamp]
        self._last_confident = -math.inf  # newest good row at min_confidence (any shifts) [stamp]
        self._last_line: tuple[float, float] | None = None  # the last good row's x at H/2, H-1
        self._confident_line: tuple[float, float] | None = None  # the same, last confident row
        self._approach = False            # the last row was an end-of-row frame
        self._seen_row = False
        self._window: deque[tuple[float, bool]] = deque()  # (arrival, good)
        self._good_streak = 0
        self._eor_streak = 0
        self._abort_streak = 0
        self.last_problem = ""            # why the last row was not good ('' when it was)
        self._follow = ZERO
        self._follow_time = -math.inf
        self._follow_hist: deque[tuple[float, float]] = deque(maxlen=2000)
        self._following_since = -math.inf
        self._exit: ExitManoeuvre | None = None
        self._exit_elapsed = 0.0
        self._exit_resumed = math.nan
        self._exit_distance = 0.0
        self._end_ahead = math.nan        # [m] the row's end ahead of base_link at the exit start
        self._end_seen = math.nan         # [m] the same, that frame's raw end of row
        self._view_near = 0.0             # [m] the image's bottom edge ahead, at the exit start
        self._headland_rows = 0           # full rows seen EXITING past the row's end (ignored)
        self._last_cmd: tuple[float, float] | None = None  # (time, v) of the last EXITING tick
        self._odom: tuple[float, float, float] | None = None  # (time, x, y)
        self._odom_pose: tuple[float, float, float, float] | None = None  # (time, x, y, yaw)
        self._yaw_hist: deque[tuple[float, float]] = deque(maxlen=2000)  # FOLLOWING odom yaw
        self._exit_start_odom: tuple[float, float] | None = None  # odom (x, y) at the exit start
        # this row's end as its first exit aborted as a false end of row measured it: odom (x,
        # y, row heading). The headland may have begun there (the rows followed since were a
        # gap's or the headland's, and nothing tells which): the robot stays within
        # turn.headland_depth of it, the next exit fits the rows before it and the turn counts
        # the headland from it
        self._false_end: tuple[float, float, float] | None = None
        self._exit_cap = math.inf         # [m] the exit's path up to that headland's edge
        self._row_heading: float | None = None  # the row's heading in odom (exit start)
        # FOLLOWING this row (through false-end aborts; cleared when the row is done, _go):
        # the good rows' ground segments in odom (the line exit) and the followed row at
        # base_link (the row-jump guard; also cleared at an exit's start)
        self._row_memory = FollowedRowMemory()
        self._row_jump = RowJumpGuard()
        self._jump_rejected = False       # the newest row was rejected by _jumped
        self.exit_line: RowLine | None = None  # the row line of the current (or last) line exit
        self.rows_done = 0                # rows of the field plan driven to their exit's end
        self.turns = 0                    # headland turns started
        # the row detector's track and end-of-row filter no longer belong to the rows ahead
        # (a turn started, a re-acquisition started, the robot turned on the spot onto the
        # rows): the node calls row_detector's ~reset when this grows
        self.detector_resets = 0
        self.plan: TurnPlan | None = None  # the current (or last) headland turn
        self._tracker: TurnTracker | None = None
        self._turn_started = math.nan     # [s] of the current turn (time in SAFE_STOP included)
        # ACQUIRING (the next row after the turn; kept through a SAFE_STOP that resumes it)
        self.reacquisition: RowReacquisition | None = None
        self._fresh_streak = 0            # consecutive fresh CropRows (resume of a turn)
        self._turn_in = AcquisitionTurnIn()  # WAITING: the turn on the spot towards a row

    def on_row(self, det: RowDetection | None, now: float, stamp: float | None = None
               ) -> RowState:
        """A CropRow arrived at ``now`` with image stamp ``stamp`` (``det`` None: a message that
        could not be decoded)."""
        if not self._tick(now):
            return self._state
        p = self.params
        stamp_f = self._now if stamp is None else _num(stamp)
        fresh = math.isfinite(stamp_f) and abs(self._now - stamp_f) <= p.max_age
        if fresh:
            self._last_row = max(self._last_row, min(stamp_f, self._now))
            self._seen_row = True
        good = fresh and self.is_good(det)
        # the row's line on the ground at base_link, for the row-jump guard and its reference
        ground = (row_in_base_link(det, self.camera, self.mounting)
                  if good and self._state in (RowState.FOLLOWING, RowState.SAFE_STOP) else None)
        if good and self._jumped(ground):
            good = False
            self._jump_rejected = True  # the controller node's twist for it is not followed
        elif good:
            self._jump_rejected = False
        if not fresh:
            age = self._now - stamp_f
            self.last_problem = (f"stale row ({age:.2f} s old)" if math.isfinite(age)
                                 else "row without a usable stamp")
        end_frame = fresh and not good and self._end_of_row_frame(det)
        self._approach = end_frame
        if not end_frame:
            self._window.append((self._now, good))
        if good:
            self._good_streak += 1
            self._last_good = max(self._last_good, min(stamp_f, self._now))
            if int(_num(getattr(det, "shifts", 0))) == 0:
                self._last_full = max(self._last_full, min(stamp_f, self._now))
                self._full_since_end += 1
            else:
                self._last_end_good = max(self._last_end_good, min(stamp_f, self._now))
                self._full_since_end = 0
            self._last_line = _line_xs(det)
            if _num(getattr(det, "confidence", math.nan)) >= p.min_confidence:
                self._last_confident = max(self._last_confident, min(stamp_f, self._now))
                self._confident_line = self._last_line
            if self._state == RowState.FOLLOWING:
                self._keep_row_segment(det)
                if ground is not None:
                    self._row_jump.follow(ground[0], self._now)
            if self.controller is not None:
                try:
                    v, omega = self.controller(det)
                except Exception:  # a controller failure must never reach the wheels
                    v, omega = math.nan, math.nan
                self._set_follow(v, omega)
        else:
            self._good_streak = 0
        self._eor_streak = self._eor_streak + 1 if fresh and self.eor_in_band(det) else 0
        self._fresh_streak = self._fresh_streak + 1 if fresh else 0
        full_row = good and _num(getattr(det, "shifts", math.nan)) == 0
        self._abort_streak = self._abort_streak + 1 if full_row else 0
        if full_row and self._state == RowState.EXITING and self.past_row_end:
            self._headland_rows += 1

        share = self.good_share
        if self._state == RowState.WAITING:
            if self._good_streak >= p.acquire_frames and share >= p.stop_share:
                self._start_following("row acquired")
            elif good:
                self._aim_turn_in(det)
        elif self._state == RowState.FOLLOWING:
            if self._eor_streak >= p.exit_confirm_frames and self._end_in_view():
                self._start_exit(det)
        elif self._state == RowState.EXITING:
            if self._abort_streak >= p.abort_frames and not self.past_row_end:
                self._pause_exit()
                self._note_false_end()
                # the exit's headland frames say nothing about the rows now ahead
                self._window = deque(x for x in self._window if x[1])
                self._start_following(
                    f"false end of row: {self._abort_streak} full rows ahead")
        elif self._state == RowState.ACQUIRING:
            self._acquire(det, good)
        elif self._state == RowState.SAFE_STOP:
            if self._resume == RowState.WAITING:
                if fresh:
                    self._go(RowState.WAITING, "crop_row again")
            elif self._resume == RowState.SAFE_STOP:
                pass  # an exit interrupted past the row's end: no row here to resume on
            elif self._resume in (RowState.TURNING, RowState.ACQUIRING):
                if self._fresh_streak >= p.recover_frames and self.odom_pose() is not None:
                    self._go(self._resume, "crop_row and odometry again: "
                                           f"{self._resume.value.lower()} resumed")
            elif self._good_streak >= p.recover_frames and share >= p.stop_share:
                self._start_following("good rows again")
        self._watchdog()
        return self._state

    def on_follow(self, v: float, omega: float, now: float) -> None:
        """A follow twist (the controller's ``cmd_vel_follow``) arrived at ``now``. After a row
        rejected as another row (``row_jump_max``) the twist of the last good row is held: the
        controller steers by every valid row, the neighbour too."""
        if self._tick(now) and not self._jump_rejected:
            self._set_follow(v, omega)

    def on_odom(self, x: float, y: float, now: float, yaw: float | None = None) -> None:
        """Wheel odometry at ``now``: base_link (x, y) [m] and ``yaw`` [rad] in the odom frame.
        While EXITING, the path length between fresh samples counts towards ``exit.distance``;
        while FOLLOWING the yaw is kept for the heading-hold exit (``exit.mode`` "hold")."""
        if not self._tick(now):
            return
        x, y = _num(x), _num(y)
        yaw_f = _num(yaw) if yaw is not None else math.nan
        if not (math.isfinite(x) and math.isfinite(y)):
            self._odom = None
            self._odom_pose = None
            return
        prev = self._odom
        if (prev is not None and self._state in (RowState.EXITING, RowState.ACQUIRING)
                and self._now - prev[0] <= self.params.odom_timeout):
            step = math.hypot(x - prev[1], y - prev[2])
            if step < 10.0:  # a jump (odometry reset) is not travel
                if self._state == RowState.EXITING:
                    self._exit_distance += step
                elif self.reacquisition is not None:
                    self.reacquisition.distance += step
        self._odom = (self._now, x, y)
        if not math.isfinite(yaw_f):
            self._odom_pose = None
            return
        self._rebase_turn_in(yaw_f)
        self._odom_pose = (self._now, x, y, yaw_f)
        if self._state == RowState.FOLLOWING:
            self._yaw_hist.append((self._now, yaw_f))

    def odom_yaw(self) -> float | None:
        """The odometry yaw when fresh (at most ``odom_timeout`` old), else None."""
        o = self.odom_pose()
        return None if o is None else o[2]

    def odom_pose(self) -> tuple[float, float, float] | None:
        """The odometry (x, y, yaw) when fresh (at most ``odom_timeout`` old), else None."""
        o = self._odom_pose
        if o is None or self._now - o[0] > self.params.odom_timeout:
            return None
        return o[1], o[2], o[3]

    def update(self, det: RowDetection | None, now: float, stamp: float | None = None
               ) -> RowState:
        """One tick: ``det`` is the CropRow received since the last tick, or None if none came."""
        if det is not None:
            return self.on_row(det, now, stamp)
        if self._tick(now):
            self._watchdog()
        return self._state

    def command(self, now: float) -> Twist:
        """The twist to publish at ``now`` (call at ``params.rate_hz``); runs the timers first."""
        if not self._tick(now):
            return ZERO
        self._integrate_exit()
        self._watchdog()
        limits = self.params.limits
        if self._state == RowState.FOLLOWING:
            if self._follow_time < self._following_since:
                return ZERO  # no follow twist since (re)acquiring the row
            scale = self.speed_scale
            return safe_twist(self._follow.v * scale, self._follow.omega * scale, limits)
        if self._state == RowState.EXITING and self._exit is not None:
            if isinstance(self._exit, RowLineExit):
                cmd = self._exit.command(self.exit_elapsed, self.odom_pose())
            elif isinstance(self._exit, HeadingHoldExit):
                cmd = self._exit.command(self.exit_elapsed, self.odom_yaw())
            else:
                cmd = self._exit.command(self.exit_elapsed)
            self._last_cmd = (self._now, cmd.v)
            return cmd
        if self._state == RowState.TURNING and self._tracker is not None:
            pose = self.odom_pose()
            if pose is None:
                return ZERO
            cmd = self._tracker.command(*pose)
            if self._tracker.done:
                self._start_acquiring()
                return self._acquire_command()
            return cmd
        if self._state == RowState.ACQUIRING:
            return self._acquire_command()
        if self._state == RowState.WAITING:
            return self._turn_in_command()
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
    def good_share(self) -> float:
        """Share of good rows among the CropRows of the last ``good_window`` s (0 when none)."""
        self._prune()
        if not self._window:
            return 0.0
        return sum(g for _, g in self._window) / len(self._window)

    @property
    def speed_scale(self) -> float:
        """Factor of the follow twist: 1 at a share >= full_share, 0 at stop_share."""
        p, share = self.params, self.good_share
        if share >= p.full_share:
            return 1.0
        if share < p.stop_share or p.full_share <= p.stop_share:
            return 0.0
        return (share - p.stop_share) / (p.full_share - p.stop_share)

    @property
    def exit_elapsed(self) -> float:
        """Time spent EXITING [s] (pauses in SAFE_STOP excluded)."""
        if self._state == RowState.EXITING and math.isfinite(self._exit_resumed):
            return self._exit_elapsed + max(0.0, self._now - self._exit_resumed)
        return self._exit_elapsed

    @property
    def exit_distance(self) -> float:
        """Path length of the current or last exit [m] (odometry, or v*t without it)."""
        return self._exit_distance

    @property
    def exit_target(self) -> float:
        """Path length [m] the current (or last) exit drives: the row's end ahead at the exit's
        start (on the ground) plus ``exit.past_end``; ``exit.distance`` when ``past_end`` is 0
        or the end was not measured on the ground."""
        ep = self.params.exit
        if ep.past_end > 0.0 and math.isfinite(self._end_ahead):
            target = self._end_ahead + ep.past_end
        else:
            target = ep.distance
        return min(target, self._exit_cap)

    @property
    def abort_limit(self) -> float:
        """Exit distance [m] up to which full rows ahead abort the exit as a false end of row:
        until the camera's nearest ground (the image's bottom edge, ``view_near``) reaches the
        row's end measured on the ground at the exit's start, plus ``abort_past_end``. A gap's
        rows show in the image's top band from the exit's start (gaps up to the look-ahead
        minus ``view_near``, about 3.4 m with the default camera); rows first seen when the
        whole view lies past the end are the headland's (weeds, a false detection). Unmeasured
        end: base_link's distance to the nominal ``turn.row_end_ahead``."""
        if math.isfinite(self._end_ahead):
            end = max(0.0, self._end_ahead - self._view_near)
        else:
            end = self.params.turn.row_end_ahead
        return end + self.params.abort_past_end

    @property
    def view_near(self) -> float:
        """Ground distance [m] ahead of base_link of the image's bottom edge (centre column; the
        camera pitches about its x axis, so the whole edge) with the current camera geometry; 0
        when that edge does not reach the ground or lies behind base_link. An exit uses the
        value of its start (with the end it measured then)."""
        g = pixel_to_ground(self.camera.cx, self.camera.height - 0.5, self.mounting, self.camera)
        return max(0.0, g[0]) if g is not None and math.isfinite(g[0]) else 0.0

    @property
    def past_row_end(self) -> bool:
        """EXITING with the camera's view past the row's end it measured (``abort_limit``):
        rows seen now lie in the headland and do not abort the exit."""
        return self._state == RowState.EXITING and self._exit_distance >= self.abort_limit

    @property
    def exit_start_command(self) -> Twist | None:
        """(v, omega_EOR) of the current or last exit manoeuvre."""
        return None if self._exit is None else Twist(self._exit.v, self._exit.omega_eor)

    @property
    def target_step(self) -> int:
        """Signed row step (+ left) of the next (or current) headland turn."""
        return self.params.turn.step(self.turns)

    def is_target_row(self, det: RowDetection | None, tol_offset: float, tol_deg: float
                      ) -> bool:
        """ACQUIRING: a good row whose bottom point lies within ``tol_offset`` of the half width
        of the image centre and whose angle is within ``tol_deg``: the target row (the turn
        ends on its line; a neighbour would appear about one spacing to the side), and
        its line on the ground (camera geometry) within ``turn.acquire_max_lateral`` spacings of
        base_link and ``tol_deg`` of the robot's heading."""
        try:
            off = abs(float(det.lateral_offset_px)) / (float(det.width) / 2.0)
            ang = abs(math.degrees(float(det.heading_error_rad)))
        except (AttributeError, TypeError, ValueError, ZeroDivisionError):
            return False
        if not (math.isfinite(off) and math.isfinite(ang) and off <= tol_offset
                and ang <= tol_deg):
            return False
        # metric: the row line on the ground near base_link and near the robot's heading
        got = row_in_base_link(det, self.camera, self.mounting)
        tp = self.params.turn
        return (got is not None and abs(got[0]) <= tp.acquire_max_lateral * tp.row_spacing
                and abs(math.degrees(got[1])) <= tol_deg)

    def is_good(self, det: RowDetection | None) -> bool:
        """A row to follow (freshness aside): valid, finite, not from the fallback anchor,
        confidence >= ``min_confidence``. Sets ``last_problem``."""
        problem = self._row_problem(det)
        self.last_problem = problem
        return not problem

    def _row_problem(self, det) -> str:
        if det is None:
            return "undecodable row"
        if not _flag(getattr(det, "valid", False)):
            return "invalid row"
        values = [_num(getattr(det, k, math.nan)) for k in
                  ("anchor_x", "anchor_y", "bottom_x", "bottom_y", "heading_error_rad", "lateral_offset_px")]
        # shifts: absent reads as a full row (0); a NaN or inf one is garbage, not a row
        if not all(math.isfinite(x) for x in values) or not math.isfinite(
                _num(getattr(det, "shifts", 0))):
            return "non-finite row"
        if _num(getattr(det, "shifts", math.nan)) == FALLBACK_SHIFTS:
            return "row from the fallback anchor"
        conf = _num(getattr(det, "confidence", math.nan))
        p = self.params
        if not conf >= p.min_confidence:
            # a row shortened by its end in view scores lower: accepted down to
            # end_min_confidence, but only within end_approach of the last good full-length row
            # -- or, for a camera that sees the row's end from the start (no full-length row
            # ever: a high or shallow camera), within end_approach of the last confident row
            # when it continues the previous good row (its x at the image's middle and bottom
            # within end_gate_px): the same row, scored lower by the scan than by the
            # acquisition's near-field search (docs/sim.md "Trials that never ran")
            shifted = _num(getattr(det, "shifts", math.nan)) in (1, 2)
            if shifted and conf >= p.end_min_confidence:
                if self._now - self._last_full <= p.end_approach:
                    return ""
                if (self._now - self._last_confident <= p.end_approach
                        and self._continues(det)):
                    return ""
            return f"confidence {conf:.3f} < {p.min_confidence:g}"
        return ""

    def _jumped(self, ground) -> bool:
        """A good row (``ground``: its line at base_link, ``row_in_base_link``) that is another
        row than the followed one (``RowJumpGuard``, ``row_jump_max`` / ``row_jump_after``),
        while FOLLOWING or in a SAFE_STOP that would resume FOLLOWING. Sets ``last_problem``."""
        if not (self._state == RowState.FOLLOWING or (self._state == RowState.SAFE_STOP
                                                      and self._resume == RowState.FOLLOWING)):
            return False
        p = self.params
        problem = self._row_jump.problem(None if ground is None else ground[0], self._now,
                                         p.row_jump_max, p.row_jump_after)
        if problem:
            self.last_problem = problem
        return bool(problem)

    def _continues(self, det) -> bool:
        """The row lies within ``end_gate_px`` of the last good row and of the last confident
        one at the image's middle and bottom rows: the same row, a frame later, and no chain of
        weak rows drifting away from the row that was confidently seen (each within the gate of
        the one before, a neighbour a few frames on)."""
        xs = _line_xs(det)
        if xs is None or self._last_line is None or self._confident_line is None:
            return False
        gate = self.params.end_gate_px
        return all(abs(a - b) <= gate for ref in (self._last_line, self._confident_line)
                   for a, b in zip(xs, ref))

    def _end_in_view(self) -> bool:
        """The row's end was in view lately: a good row with it (shifts >= 1) within
        ``end_hold``, and fewer than ``abort_frames`` good full-length rows since. One full row
        amid the row's end (a steep camera over maize 0.9 m before the end: the network drew the
        row on into the headland for one frame, and the robot stopped in SAFE_STOP short of
        the end) is no row going on; ``abort_frames`` of them are, as in EXITING."""
        return (self._now - self._last_end_good <= self.params.end_hold
                and self._full_since_end < self.params.abort_frames)

    def _end_of_row_frame(self, det) -> bool:
        """A frame of the row's end coming down the image: every anchor band failed (shifts 3)
        with the end of row measured (finite ``eor_raw``), while FOLLOWING with the row's end
        in view lately (``_end_in_view``). Not a good row, but it neither counts against the
        share nor stops the robot before ``end_hold``: the end of row is being confirmed. A
        sudden shifts-3 frame (a photo, an occlusion) after full rows is no end of row."""
        return (self._state == RowState.FOLLOWING and det is not None and self._end_in_view()
                and _num(getattr(det, "shifts", math.nan)) == FALLBACK_SHIFTS
                and math.isfinite(_num(getattr(det, "eor_raw", math.nan))))

    def eor_in_band(self, det: RowDetection | None) -> bool:
        """The filtered end of row has come down into the exit band: the detector's
        ``eor_detected`` (the band is the end-of-row filter's, ``EorParams``) with a finite
        ``eor_filtered`` behind it, and this frame's anchor ROI was shifted (shifts >= 1: the row
        ends in view; a full row, shifts 0, contradicts the lagging filter)."""
        if det is None or not _flag(getattr(det, "eor_detected", False)):
            return False
        if _num(getattr(det, "shifts", math.nan)) not in (1, 2, 3):
            return False
        return math.isfinite(_num(getattr(det, "eor_filtered", math.nan)))

    # -- internals ----------------------------------------------------------------------------

    def _tick(self, now: float) -> bool:
        now = _num(now)
        if not math.isfinite(now):
            return False
        if now < self._now - CLOCK_JITTER:
            self._now = now
            self.reset(now, "clock jumped back")
        self._now = max(self._now, now)
        return True

    def _prune(self) -> None:
        horizon = self._now - self.params.good_window
        while self._window and self._window[0][0] < horizon:
            self._window.popleft()

    def _set_follow(self, v: float, omega: float) -> None:
        self._follow = safe_twist(v, omega, self.params.limits)
        self._follow_time = self._now
        self._follow_hist.append((self._now, self._follow.omega))

    def _aim_turn_in(self, det) -> None:
        """WAITING, a good row: the turn-in aims at the odometry yaw that lays the robot parallel
        to it (its line on the ground), at most ``acquire_turn_deg`` from the first good row's."""
        lim = math.radians(self.params.acquire_turn_deg)
        pose = self.odom_pose()
        got = row_in_base_link(det, self.camera, self.mounting) if lim > 0 else None
        if pose is None or got is None:
            return
        self._turn_in.aim(pose[2], got[1], lim)

    def _rebase_turn_in(self, yaw: float) -> None:
        """A new odometry yaw for the turn-in (``AcquisitionTurnIn.rebase``: a yaw jump of the
        odom frame moves its yaws, stale odometry forgets them)."""
        prev = self._odom_pose
        dt = self._now - prev[0] if prev is not None else math.inf
        self._turn_in.rebase(yaw, prev[3] if prev is not None else math.nan, dt,
                             self.params.odom_timeout, self.params.limits.max_omega)

    def _turn_in_command(self) -> Twist:
        """WAITING: zero, except the acquisition turn-in: a good row was seen (within
        ``good_window``) but not confirmed (the last row was not good), the robot turns on the
        spot (v = 0) towards its direction at up to ``acquire_turn_omega``, on fresh odometry,
        until within TURN_IN_TOLERANCE_DEG. A camera that sees past the row's end, the row at a
        large start heading leaving the image side, found it in one frame and lost it in the
        next; parallel to it, the row lies in view. Nothing moves without fresh rows (the row
        watchdog) and odometry, and the row still needs ``acquire_frames`` good ones in a row."""
        p, pose = self.params, self.odom_pose()
        if (pose is None or self._good_streak > 0
                or self._now - self._last_good > p.good_window):
            return ZERO
        return self._turn_in.command(pose[2], p.exit.heading_gain, p.acquire_turn_omega,
                                     p.limits)

    def _start_following(self, reason: str) -> None:
        self._following_since = self._now
        self._eor_streak = 0
        self._go(RowState.FOLLOWING, reason)

    def _start_exit(self, det=None) -> None:
        v, omega = self._follow
        end = row_end_ahead(det, self.mounting, self.camera)
        self._end_ahead = math.nan if end is None else end
        raw = row_end_ahead(det, self.mounting, self.camera, raw=True)
        self._end_seen = math.nan if raw is None else raw
        self._view_near = self.view_near  # the same geometry as the end, for the whole exit
        window = self.params.eor_omega_window
        if window > 0.0:
            recent = [w for t, w in self._follow_hist if t >= self._now - window]
            omega = sum(recent) / len(recent) if recent else omega
        pose = self.odom_pose()
        self._exit_start_odom = None if pose is None else (pose[0], pose[1])
        w = max(0.5, window)
        recent = [yaw for t, yaw in self._yaw_hist if t >= self._now - w]
        self._row_heading = (circular_mean(recent) if pose is not None and len(recent) >= 3
                             else None)
        edge = self._to_false_end_edge(pose)
        self._exit_cap = math.inf if edge is None else max(0.0, edge)
        line, why = self._fit_exit_line(pose)
        hold = self._hold_heading(window)
        if line is not None and hold is not None:
            # the hold is the robot's mean yaw over the last window: on a bend the row's
            # direction at the robot has turned on by curvature x v x window / 2 since
            hold += line.curvature * abs(v) * max(0.5, window) / 2.0
            w = self.params.exit.line_heading_weight
            psi = math.atan2(w * math.sin(line.heading) + (1 - w) * math.sin(hold),
                             w * math.cos(line.heading) + (1 - w) * math.cos(hold))
            line = line._replace(heading=psi)
        self.exit_line = line
        if line is not None:
            self._exit = RowLineExit(v, line, self.params.exit, self.params.limits)
            along, e, herr = line.offset(*pose)
            # the turn's row frame: the fitted row line (a bent one: its tangent at the row's
            # end, the end that far along it as the arc is long), level with the robot
            ex, ey, eh = line.end
            back = max(0.0, line.length) if line.curvature else -along
            self._row_heading = eh
            self._exit_start_odom = (ex - back * math.cos(eh), ey - back * math.sin(eh))
            bend = (f", bend radius {1 / line.curvature:+.0f} m for {line.length:.2f} m"
                    if line.curvature else "")
            reason = (f"end of row (tracking the row line on odometry: robot {100 * e:+.1f} cm, "
                      f"{math.degrees(herr):+.2f} deg off it{bend}, {self._eor_streak} frames)")
        elif hold is not None:
            self._exit = HeadingHoldExit(v, hold, self.params.exit, self.params.limits)
            reason = (f"end of row (holding heading {math.degrees(hold):+.2f} deg on odometry, "
                      f"{self._eor_streak} frames{why})")
        else:
            self._exit = ExitManoeuvre(v, omega, self.params.exit, self.params.limits)
            reason = f"end of row (omega_EOR={omega:+.3f} rad/s, {self._eor_streak} frames)"
        if self.params.exit.past_end > 0.0 and math.isfinite(self._end_ahead):
            reason += (f"; the row's end {self._end_ahead:.2f} m ahead on the ground, exit "
                       f"{self.exit_target:.2f} m")
        # the rows after a false end (or a SAFE_STOP in the exit) are judged against rows seen
        # after it: the exit moved the robot sideways onto its line, or held a heading
        self._row_jump.clear()
        self._exit_elapsed = 0.0
        self._exit_resumed = self._now
        self._exit_distance = 0.0
        self._last_cmd = None
        self._abort_streak = 0
        self._headland_rows = 0
        self._go(RowState.EXITING, reason)

    def _keep_row_segment(self, det) -> None:
        """A good row while FOLLOWING with a fresh odometry pose: its ground segment in the
        odometry frame, for the line exit (``FollowedRowMemory.keep``)."""
        if self.params.exit.mode != "line":
            return
        pose = self.odom_pose()
        if pose is None:
            return
        self._row_memory.keep(det, pose, self.params.exit, self.mounting, self.camera)

    def _fit_exit_line(self, pose) -> tuple[RowLine | None, str]:
        """The row line for the line exit (None, and why not, when it is not used):
        ``FollowedRowMemory.fit`` through the followed row's segments, a bend followed up to the
        row's end seen by the exit's first frame (``_seen_end``)."""
        if self.params.exit.mode != "line" or pose is None:
            return None, ""
        return self._row_memory.fit(pose, self.params.exit, self._seen_end(), self._false_end)

    def _note_false_end(self) -> None:
        """An exit aborted as a false end of row: the row's end it measured (odom), the row's
        first such end only (the nearest the headland may have begun)."""
        if (self._false_end is not None or self._exit_start_odom is None
                or self._row_heading is None or not math.isfinite(self._end_ahead)):
            return
        sx, sy = self._exit_start_odom
        h = self._row_heading
        self._false_end = (sx + self._end_ahead * math.cos(h), sy + self._end_ahead * math.sin(h),
                           h)

    def _to_false_end_edge(self, pose) -> float | None:
        """Distance [m] the robot may drive along the row from ``pose`` before a body corner
        reaches the headland's edge counted from ``_false_end`` as the turn counts it
        (``headland_limit``); None without one."""
        if self._false_end is None or pose is None:
            return None
        ex, ey, h = self._false_end
        tp = self.params.turn
        c, s_ = math.cos(h), math.sin(h)
        reach = max((cx - ex) * c + (cy - ey) * s_ for cx, cy in body_corners(pose, tp))
        return headland_limit(0.0, tp) - reach

    def _seen_end(self) -> float:
        """How far ahead [m] the exit's first frame saw the row: its own end of row on the
        ground (``eor_raw``, not the lagging filter's value, and never beyond it), 0 when
        unmeasured. The ground segments reach only ``line_segment`` past each row's bottom
        point: a camera that sees far (the row's end enters the exit band 3 m ahead) saw the
        row a metre beyond its farthest segment point, and a bend stopped there left the robot
        heading off the row's end by that metre's turn."""
        seen, end = self._end_seen, self._end_ahead
        if not (math.isfinite(seen) and math.isfinite(end)):
            return 0.0
        return max(0.0, min(seen, end))

    def _hold_heading(self, window: float) -> float | None:
        """The row's heading in the odom frame for the hold exit: the mean odometry yaw over the
        last ``window`` (at least 0.5 s) of following; None without fresh odometry."""
        if self.params.exit.mode not in ("hold", "line") or self.odom_yaw() is None:
            return None
        w = max(0.5, window)
        recent = [yaw for t, yaw in self._yaw_hist if t >= self._now - w]
        return circular_mean(recent) if len(recent) >= 3 else None

    def _integrate_exit(self) -> None:
        """v*t of the exit commands while the odometry is not fresh."""
        if self._state != RowState.EXITING:
            self._last_cmd = None
            return
        if self._last_cmd is not None:
            t0, v = self._last_cmd
            odom_fresh = (self._odom is not None
                          and self._now - self._odom[0] <= self.params.odom_timeout)
            if not odom_fresh:
                self._exit_distance += abs(v) * max(0.0, self._now - t0)
        self._last_cmd = None

    def _watchdog(self) -> None:
        p, now, state = self.params, self._now, self._state
        if state == RowState.EXITING:
            if self._exit_distance >= self.exit_target:
                done = f"{self._exit_distance:.2f} m"
            elif self.exit_elapsed >= p.exit.duration:
                done = f"{p.exit.duration:g} s"
            else:
                done = ""
            if done:
                ignored = (f" ({self._headland_rows} full rows seen with the camera's view "
                           f"past the row's end after {self.abort_limit:.2f} m of exit ignored: "
                           f"the headland's)" if self._headland_rows else "")
                self._pause_exit()
                self._end_exit(f"exit done: {done}{ignored}")
                return
        turning = state in (RowState.TURNING, RowState.ACQUIRING)
        if turning and self._turn_checks():
            return
        if state not in (RowState.WAITING, RowState.FOLLOWING, RowState.EXITING,
                         RowState.TURNING, RowState.ACQUIRING):
            return
        if state == RowState.WAITING and not self._seen_row:
            return
        if now - self._last_row > p.row_timeout:
            self._safe_stop(f"no fresh crop_row for {p.row_timeout:g} s",
                            self._last_row + p.row_timeout)
        elif turning and self.odom_pose() is None:
            self._safe_stop(f"no fresh odometry for {p.odom_timeout:g} s during the "
                            f"{'turn' if state == RowState.TURNING else 're-acquisition'}")
        elif state == RowState.FOLLOWING:
            share = self.good_share
            grace = p.end_hold if self._approach else p.invalid_grace
            edge = self._to_false_end_edge(self.odom_pose())
            if edge is not None and edge <= 0.0:
                self._safe_stop(f"rows followed up to the headland's edge "
                                f"({p.turn.headland_depth:g} m) past this row's end measured by "
                                "an exit aborted as a false end of row: a gap that long or the "
                                "headland's rows", final=True)
            elif now - self._last_good > grace:
                why = (" (end of row not confirmed)" if self._approach else
                       f" (last: {self.last_problem})" if self.last_problem else "")
                self._safe_stop(f"no good crop_row for {grace:g} s{why}")
            elif share < p.stop_share:
                why = f" (last: {self.last_problem})" if self.last_problem else ""
                self._safe_stop(f"good-row share {share:.2f} < {p.stop_share:g} over "
                                f"{p.good_window:g} s{why}")
            elif (self.controller is None
                  and now - max(self._follow_time, self._following_since) > p.follow_timeout):
                self._safe_stop(f"no follow twist for {p.follow_timeout:g} s")

    # -- field plan: headland turn and re-acquisition ----------------------------------------

    def _end_exit(self, reason: str) -> None:
        """The exit is done: HALTED after the plan's last row, else the headland turn."""
        tp = self.params.turn
        self.rows_done += 1
        if self.rows_done >= tp.rows:
            self._go(RowState.HALTED, reason + (f" (row {self.rows_done} of {tp.rows}: field "
                                                "done)" if tp.rows > 1 else ""))
            return
        pose = self.odom_pose()
        if pose is None or self._exit_start_odom is None or self._row_heading is None:
            self._go(RowState.HALTED, f"{reason}; no headland turn: no fresh odometry through "
                                      "the exit")
            return
        step = self.target_step
        psi = self._row_heading
        ux, uy = math.cos(psi), math.sin(psi)
        sx, sy = self._exit_start_odom
        along = (pose[0] - sx) * ux + (pose[1] - sy) * uy
        # the row frame: on the row line through the exit's start, level with the robot now
        origin = (sx + along * ux, sy + along * uy, psi)
        # with the exit measured from the row's end (exit.past_end), the row ends lie where it
        # measured this row's end; else at the nominal row_end_ahead
        end = (self._end_ahead if self.params.exit.past_end > 0.0
               and math.isfinite(self._end_ahead) else tp.row_end_ahead)
        # an exit aborted before measured the row's end nearer: the headland may begin there
        headland_from = None
        if self._false_end is not None:
            fx, fy, _ = self._false_end
            headland_from = (fx - origin[0]) * ux + (fy - origin[1]) * uy
        plan = plan_turn(origin, step, end - along, tp, headland_from)
        self.plan = plan
        if not plan.ok:
            self._go(RowState.HALTED, f"{reason}; no headland turn: {plan.reason}")
            return
        self.turns += 1
        self.detector_resets += 1
        self._tracker = TurnTracker(plan, tp, self.params.limits)
        self.reacquisition = None
        self._turn_started = self._now
        self._go(RowState.TURNING, f"{reason}; {plan.reason} (row {self.rows_done + 1} of "
                                   f"{tp.rows})")

    def _start_acquiring(self) -> None:
        plan = self.plan
        self.reacquisition = RowReacquisition(plan, self.params,
                                              self._next_row_curvature(plan.step), self._now)
        self.detector_resets += 1
        self._go(RowState.ACQUIRING, f"turn done ({plan.kind}): approaching the row "
                                     f"{plan.step:+d} over")

    def _acquire(self, det, good: bool) -> None:
        """A CropRow while ACQUIRING: rows consistent with the target row, until aligned."""
        tp, acq = self.params.turn, self.reacquisition
        if acq is None:
            return
        target = good and self.is_target_row(det, tp.acquire_max_offset,
                                             tp.acquire_max_heading_deg)
        how = acq.on_row(det, good, target, self.odom_pose(), self._now, self._last_good,
                         self.camera, self.mounting)
        if how is not None:
            # the headland frames of the turn and the approach say nothing about the row now
            # ahead (as after a false end of row)
            self._window = deque(x for x in self._window if x[1])
            self._start_following(f"row {self.rows_done + 1} acquired after "
                                  f"{acq.distance:.2f} m ({how})")

    def _next_row_curvature(self, step: int) -> float:
        """The target row's bend ``step`` rows over after the last exit's row line
        (``next_row_curvature``; 0 without a bent exit line)."""
        line = self.exit_line
        return next_row_curvature(line.curvature if line is not None else 0.0, step,
                                  self.params.turn.row_spacing)

    def _acquire_command(self) -> Twist:
        acq = self.reacquisition
        if acq is None:
            return ZERO
        cmd = acq.command(self.odom_pose(), self._now, self._follow, self._follow_time,
                          self._last_good)
        if acq.take_detector_reset():
            self.detector_resets += 1
        return cmd

    def _turn_checks(self) -> bool:
        """TURNING / ACQUIRING limits; True when they ended the manoeuvre (HALTED)."""
        tp = self.params.turn
        if self._now - self._turn_started > tp.timeout:
            self._go(RowState.HALTED, f"headland turn and re-acquisition not done after "
                                      f"{tp.timeout:g} s")
            return True
        if self._state != RowState.ACQUIRING:
            return False
        failed = (self.reacquisition.failure(self.odom_pose(), self.last_problem)
                  if self.reacquisition is not None else None)
        if failed is not None:
            self._go(RowState.HALTED, failed)
            return True
        return False

    def _pause_exit(self, at: float | None = None) -> None:
        """Stop the exit clock at ``at`` (default now)."""
        if math.isfinite(self._exit_resumed):
            at = self._now if at is None else min(self._now, at)
            self._exit_elapsed += max(0.0, at - self._exit_resumed)
        self._exit_resumed = math.nan
        self._last_cmd = None

    def _safe_stop(self, reason: str, since: float | None = None, final: bool = False) -> None:
        """SAFE_STOP, and what resumes when the rows come back; ``final``: nothing does (until
        reset)."""
        if self._state == RowState.EXITING:
            self._pause_exit(since)
        if final:
            self._resume = RowState.SAFE_STOP
            reason += " (nothing resumes until reset)"
        elif self._state in (RowState.WAITING, RowState.TURNING, RowState.ACQUIRING):
            self._resume = self._state
        elif self.past_row_end:
            # the camera's view past the row's end: no row to follow, rows seen there are
            # the headland's, and the exit is never resumed blind; reset() for the next row
            self._resume = RowState.SAFE_STOP
            reason += "; the camera's view past the row's end: nothing resumes until reset"
        else:
            self._resume = RowState.FOLLOWING
        self._fresh_streak = 0
        self._good_streak = 0
        self._go(RowState.SAFE_STOP, reason)

    def _go(self, target: RowState, reason: str) -> None:
        if target != self._state:
            if self._state == RowState.WAITING:
                # the turn-in aims at rows of this WAITING only (back from SAFE_STOP, a new
                # good row aims again); its origin stays: acquire_turn_deg bounds it all
                self._turn_in.end()
            self._log(self._state, target, reason)
            self._state = target
            if target in (RowState.TURNING, RowState.HALTED, RowState.WAITING):
                # this row is done (or, WAITING, no longer known): the next exit fits the next
                # row's segments. Kept through an exit aborted by a false end of row (the same
                # row again: its next exit fits all of it, not only the frames since the abort)
                self._row_memory.clear()
                self._row_jump.clear()
                self._false_end = None
                self._exit_cap = math.inf

    def _log(self, source: RowState, target: RowState, reason: str) -> None:
        self.transitions.append(Transition(self._now, source, target, reason))
