"""ACQUIRING: the next row of a field plan taken after the headland turn (pure Python).

The turn ends in the headland, the robot facing the target row. The re-acquisition stands up to
ALIGN_LOOK_S reading the rows' direction on the ground (any good row: the rows are parallel),
turns on the spot onto it and lays the approach line along it (a turn ends with the odometry's
yaw error; docs/sim.md "A turn two rows over"), then drives slowly (``turn.acquire_speed``) along
that line on odometry until ``acquire_frames`` consecutive good rows are consistent with the
target row (``RowStateMachine.is_target_row``), then steers by the follow twist at that speed.
It is done when those rows are aligned: the row line on the ground at base_link within the entry
tolerances, read straight or, after a bent row, as bent as the next row is expected to be
(``next_row_curvature``, ``bent_row_reading``). The state machine owns one per turn, feeds it
rows and odometry travel, and asks it for the command, the entry and its limits.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .exit import wrap
from .headland_turn import LineHold, TurnPlan, bent_row_reading, row_in_base_link
from .params import CameraIntrinsics, CameraMounting, StateMachineParams
from .turn_in import TURN_IN_TOLERANCE_DEG, turn_on_the_spot
from .twist import ZERO, Twist, safe_twist

#: ACQUIRING begins standing: for up to ALIGN_LOOK_S it reads the rows' direction on the ground
#: (any good row, the target or a neighbour: rows are parallel; within ALIGN_MAX_DEG of the
#: approach line, the median of at least ALIGN_MIN_ROWS), turns on the spot onto it when it lies
#: more than TURN_IN_TOLERANCE_DEG off (``RowReacquisition.align_command``), and the approach
#: line takes that direction
ALIGN_LOOK_S = 0.5
ALIGN_MIN_ROWS = 3
ALIGN_MAX_DEG = 15.0


def next_row_curvature(kappa: float, step: int, row_spacing: float) -> float:
    """The bend [1/m, + left] of the target row ``step`` rows over (+ left), driven the other
    way, after a row whose exit line bent by ``kappa``: the rows of a bent field are concentric,
    so the last row's centre lies 1/kappa to its side; the target row lies step x row_spacing
    nearer it and, driven back, bends the other way: -kappa / (1 - kappa step spacing). 0 after
    a straight row, or when the target row would lie at or beyond the bend's centre."""
    if not (kappa != 0.0 and math.isfinite(kappa)):
        return 0.0
    rest = 1.0 - kappa * step * row_spacing
    return -kappa / rest if rest > 0.0 else 0.0


class RowReacquisition:
    """One ACQUIRING: the approach along the target row's line and the entry test.

    ``plan``: the headland turn just driven (its row frame and target row); ``target_kappa``:
    the target row's expected bend (``next_row_curvature``); ``now``: the start [s]. The rows
    go on the ground with the state machine's ``camera`` and ``mounting`` of each call (the
    node updates them from camera_info and tf)."""

    def __init__(self, plan: TurnPlan, params: StateMachineParams, target_kappa: float,
                 now: float):
        tp = params.turn
        self.plan, self.params = plan, params
        speed = min(tp.acquire_speed, params.limits.max_v)
        self.approach_line = LineHold(plan, (plan.turn_x, plan.target_y), math.pi, tp, speed,
                                      params.limits)
        self.target_kappa = target_kappa  # [1/m] the target row's expected bend (+ left)
        self.started = now                # [s]
        self.distance = 0.0               # [m] driven (odometry)
        self.streak = 0                   # consecutive fresh rows consistent with the target
        self.locked = False               # vision steers (consistent rows seen)
        # the streak's entry errors (lateral [m], heading [rad]) at base_link: the row line read
        # straight, and read as bent by target_kappa (inf without a bend)
        self.rows: deque[tuple[float, float, float, float]] = deque(maxlen=64)
        # the start: the rows' directions seen standing (odom yaw [rad]), the yaw to turn onto
        # (None: not yet known), whether the alignment is still running and turned the robot
        self.align_dirs: list[float] = []
        self.align_yaw: float | None = None
        self.aligning = True
        self.align_turned = False
        self._reset_detector = False

    def on_row(self, det, good: bool, target: bool, pose, now: float, last_good: float,
               camera: CameraIntrinsics, mounting: CameraMounting) -> str | None:
        """A fresh or stale CropRow: ``good`` (the state machine's test), ``target`` (good and
        consistent with the target row), ``pose`` the fresh odometry pose or None. Counts the
        consistent rows; returns the entry's description when the last ``acquire_frames`` of
        them are aligned (the row is taken), else None."""
        tp, p = self.params.turn, self.params
        if good and self.aligning and self.align_yaw is None:
            self._read_rows_direction(det, pose, camera, mounting)
        if target:
            self.streak += 1
            self.rows.append(self.entry_errors(det, camera, mounting))
        else:
            self.streak = 0
            self.rows.clear()
            if self.locked and now - last_good > p.invalid_grace:
                self.locked = False  # vision lost: back to the blind approach on odometry
        if self.streak < p.acquire_frames:
            return None
        self.locked = True
        # aligned: the row line's x at the image bottom (offset) and top (heading) near the
        # centre in each of the last acquire_frames consistent rows (the robot no longer
        # swinging through the alignment at the end of the turn)
        last = list(self.rows)[-p.acquire_frames:]

        def within(errors) -> bool:
            return all(abs(o) <= tp.entry_max_lateral
                       and abs(math.degrees(a)) <= tp.entry_max_heading_deg
                       for o, a in errors)

        # metric: the row line on the ground (camera model) at base_link, read straight; or, in
        # a bent field, read as bent as the row just driven (``target_kappa``): a straight
        # image line's chord of a bent row reads beside base_link and turned towards the bend
        # although the robot is on the row (R 40 m: 7 cm, 3.2 deg against 3 cm / 2 deg, and the
        # entry never came)
        bent = self.target_kappa != 0.0 and not within([r[:2] for r in last])
        errors = [r[2:] if bent else r[:2] for r in last]
        if not within(errors):
            return None
        first = sum(o for o, _ in errors) / len(errors)
        second = sum(a for _, a in errors) / len(errors)
        return (f"lateral {100 * first:+.1f} cm, heading {math.degrees(second):+.2f} deg "
                f"at base_link over {len(last)} rows"
                + (f", the row read as bent R {1 / self.target_kappa:+.0f} m as the last"
                   if bent else ""))

    def entry_errors(self, det, camera: CameraIntrinsics, mounting: CameraMounting
                     ) -> tuple[float, float, float, float]:
        """The entry test's errors of a consistent row: lateral [m] and heading [rad] of the row
        line on the ground at base_link (camera geometry), then the same less what a row bent
        by ``target_kappa`` under a robot on it reads (``bent_row_reading``; inf without a
        bend); a row off the ground fails."""
        got = row_in_base_link(det, camera, mounting)
        if got is None:
            return math.inf, math.inf, math.inf, math.inf
        bias = (bent_row_reading(self.target_kappa, det, camera, mounting)
                if self.target_kappa != 0.0 else None)
        if bias is None:
            return got[0], got[1], math.inf, math.inf
        return got[0], got[1], got[0] - bias[0], got[1] - bias[1]

    def _read_rows_direction(self, det, pose, camera: CameraIntrinsics,
                             mounting: CameraMounting) -> None:
        """The start, standing: a good row's direction on the ground in odom (the rows are
        parallel: a neighbour's is the target row's); ALIGN_MIN_ROWS of them within
        ALIGN_MAX_DEG of the approach line give the yaw to turn onto (their median)."""
        got = row_in_base_link(det, camera, mounting)
        if pose is None or got is None:
            return
        nominal = wrap(self.plan.origin[2] + self.approach_line.heading)  # the line in odom
        d = wrap(pose[2] + got[1] - nominal)
        if abs(d) <= math.radians(ALIGN_MAX_DEG):
            self.align_dirs.append(d)
        if len(self.align_dirs) >= ALIGN_MIN_ROWS:
            self.align_yaw = wrap(nominal + float(np.median(self.align_dirs)))

    def align_command(self, pose, now: float) -> Twist | None:
        """The start: stand while the rows' direction is read (up to ALIGN_LOOK_S), then turn on
        the spot onto it (at most ``acquire_turn_omega``) and lay the approach line along it
        through the robot's place (the turn's end, on the target row). A turn ends with the
        odometry's yaw error (2 % of 180 deg: 3.6 deg; a far camera then has a neighbour at the
        image top's centre) and the blind approach carried it across the rows. None: the
        alignment is over (no direction read in time, or aligned)."""
        p = self.params
        if self.align_yaw is None:
            if now - self.started <= ALIGN_LOOK_S:
                return ZERO
            self.aligning = False
            return None
        err = wrap(self.align_yaw - pose[2])
        if abs(err) > math.radians(TURN_IN_TOLERANCE_DEG):
            self.align_turned = True
            return turn_on_the_spot(err, p.exit.heading_gain, p.acquire_turn_omega, p.limits)
        px, py, _ = self.plan.to_row_frame(*pose)
        line = self.approach_line
        line.point = (px, py)
        line.heading = wrap(self.align_yaw - self.plan.origin[2])
        self.aligning = False
        # the track was taken while the robot stood turned off the rows: a neighbour may hold
        # the image top's centre then (a far camera, narrow rows)
        self._reset_detector = self.align_turned
        return None

    def command(self, pose, now: float, follow: Twist, follow_time: float, last_good: float
                ) -> Twist:
        """The twist at ``now``: zero without a fresh odometry ``pose``; the alignment at the
        start; then the follow twist (its path, at the approach speed) while consistent rows
        steer, else the approach line on odometry."""
        if pose is None:
            return ZERO
        if self.aligning and not self.locked:
            cmd = self.align_command(pose, now)
            if cmd is not None:
                return cmd
        speed = self.approach_line.speed
        if (self.locked and self.streak >= 1
                and follow_time >= last_good - 1e-9 and follow.v > 1e-6):
            k = speed / follow.v  # the follow path, slower
            return safe_twist(follow.v * k, follow.omega * k, self.params.limits)
        return self.approach_line.command(*pose)

    def take_detector_reset(self) -> bool:
        """True once after the alignment turned the robot on the spot onto the rows: the row
        detector's track belongs to the view before the turn."""
        reset, self._reset_detector = self._reset_detector, False
        return reset

    def failure(self, pose, last_problem: str = "") -> str | None:
        """Why the re-acquisition failed (HALTED), None while it may go on: no consistent,
        aligned row within ``turn.acquire_distance`` (``last_problem``: why the last row was
        not good), or odometry more than ``turn.max_odom_error`` spacings off the target row
        line."""
        tp = self.params.turn
        if self.distance > tp.acquire_distance:
            return (f"re-acquisition failed: no row consistent with the target row and aligned "
                    f"within {tp.acquire_distance:g} m "
                    f"({last_problem or 'rows off the image centre'})")
        if pose is not None:
            _, e, _ = self.approach_line.offset(*pose)
            if abs(e) > tp.max_odom_error * tp.row_spacing:
                return f"re-acquisition failed: odometry {e:+.2f} m off the target row line"
        return None
