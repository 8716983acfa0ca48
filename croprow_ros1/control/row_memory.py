"""The followed row on the ground in the odometry frame, and the line exit's row line.

While FOLLOWING, every good row is put on the ground through the camera geometry (its bottom
point and ``exit.line_segment`` up the detected line, never beyond the row's measured end) and
placed in the odometry frame by the odometry pose of its frame. At the exit's start the row
line is fitted through the followed row's segments (docs/sim.md "The exit: the row line tracked
on wheel odometry"). Pure Python; the state machine owns one and clears it when a row is done.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Tuple

from .exit import (
    RowLine,
    direction_curvature,
    fit_row_curve,
    fit_row_line,
    followed_row_segments,
    row_segment_on_ground,
)
from .params import CameraIntrinsics, CameraMounting, ExitParams

#: line exit on a bend over a short span: the rows seen (their ground segments' own directions)
#: must turn the same way by at least BEND_AGREEMENT of the row's fitted bend. They read 0.43-1.3
#: of a true bend in dense rows and 0.25-0.75 in sparse ones (plants 0.4-0.45 m apart: few
#: plants per view, each one's scatter turns the view's line); a straight row's noise turns
#: them either way (docs/sim.md "Sparse rows on a bend")
BEND_AGREEMENT = 0.2

#: line exit, any span: a bend must also show in the rows seen before the robot's last
#: BEND_HOLDOUT_M [m] (the row-end zone, where the rows read worst: the network follows the last
#: plants, draws the row on past its end): their parabola bends the same way by at least
#: BEND_HOLDOUT_AGREEMENT of it (when they span at least BEND_HOLDOUT_MIN_SPAN [m]; fewer say
#: nothing and the short-span rules, ``line_bend_min_span``, decide alone). A row's bend is
#: the row's over its length; one that only the last metre's rows make is theirs (121 recorded
#: exit starts of the held-out sets: two false bends dropped, 16.3 -> 8.1 and 4.2 -> 0.8 cm
#: after the halt, every true bend kept; docs/sim.md "Held-out fuzz at seed 15000")
BEND_HOLDOUT_M = 1.0
BEND_HOLDOUT_MIN_SPAN = 1.5
BEND_HOLDOUT_AGREEMENT = 0.5

Pose = Tuple[float, float, float]  # odometry (x [m], y [m], yaw [rad])


def line_window(ep: ExitParams) -> float:
    """How far back (odometry) the line exit's rows reach [m]."""
    return max(ep.line_curve_distance, ep.line_distance)


class FollowedRowMemory:
    """Ground segments of the followed row's good rows in the odometry frame, each with the
    odometry pose of its frame, kept over the last ``line_window`` metres driven (by
    distance, not by count: a slow robot at a high frame rate keeps its window)."""

    def __init__(self, maxlen: int = 20000):
        # a memory cap only (a robot standing still); the window is metres
        self._hist: deque[tuple[Pose, tuple]] = deque(maxlen=maxlen)

    def __len__(self) -> int:
        return len(self._hist)

    def __iter__(self):
        """(odometry pose, ground segment in odom) of each kept row, oldest first."""
        return iter(self._hist)

    def clear(self) -> None:
        self._hist.clear()

    def keep(self, det, pose: Pose, ep: ExitParams, mounting: CameraMounting,
             camera: CameraIntrinsics) -> None:
        """A good row ``det`` seen at odometry ``pose``: its ground segment (base_link, through
        the camera geometry) placed in the odometry frame; rows off the ground are skipped."""
        seg = row_segment_on_ground(det, mounting, camera, ep.line_segment)
        if seg is None:
            return
        x, y, yaw = pose
        c, s_ = math.cos(yaw), math.sin(yaw)
        self._hist.append(((x, y, yaw), tuple((x + c * px - s_ * py, y + s_ * px + c * py)
                                              for px, py in seg)))
        hist, window = self._hist, line_window(ep)
        while hist and math.hypot(x - hist[0][0][0], y - hist[0][0][1]) > window:
            hist.popleft()

    def followed(self, pose: Pose, dist: float, max_jump: float,
                 before: Pose | None = None, skip: float = 0.0) -> list:
        """The followed row's segments seen within ``dist`` of ``pose`` (``followed_row_segments``:
        a row more than ``max_jump`` from the newest ones is another row); with ``before``
        (x, y, heading in odom) only the segments that end before that point along that
        heading; with ``skip`` only those seen at least that far from ``pose``."""
        c, s_ = (math.cos(before[2]), math.sin(before[2])) if before is not None else (0.0, 0.0)

        def ahead(seg) -> bool:
            return before is not None and max((px - before[0]) * c + (py - before[1]) * s_
                                              for px, py in seg) > 0.0

        return followed_row_segments(
            [seg for q, seg in self._hist
             if skip <= math.hypot(pose[0] - q[0], pose[1] - q[1]) <= dist and not ahead(seg)],
            max_jump)

    def _bend_held(self, pose: Pose, ep: ExitParams, before: Pose | None, kappa: float) -> bool:
        """The bend ``kappa`` also shows in the rows seen before the last BEND_HOLDOUT_M."""
        older = fit_row_curve(self.followed(pose, line_window(ep), ep.line_row_jump, before,
                                            skip=BEND_HOLDOUT_M))
        if older is None or older.s_max - older.s_min < BEND_HOLDOUT_MIN_SPAN:
            return True  # too few older rows to say: the span rules decide (line_bend_min_span)
        k_old = older.point(older.along(pose[0], pose[1]))[3]
        return k_old * kappa > 0 and abs(k_old) >= BEND_HOLDOUT_AGREEMENT * abs(kappa)

    def fit(self, pose: Pose, ep: ExitParams, bend_to_end: float = 0.0,
            before: Pose | None = None) -> tuple[RowLine | None, str]:
        """The row line for the line exit (None, and why not, when it is not used), from the
        segments seen within ``line_window`` of the robot's position ``pose``: a parabola
        through them (``fit_row_curve``), evaluated level with the robot. A bend (radius at most
        ``line_max_radius``) is followed from there up to the farthest row point seen (the
        segments' or ``bend_to_end`` [m] ahead, the exit's first frame's own end of row on the
        ground). Below ``line_curve_span`` a bend also needs the rows' own directions to turn
        with it, and below ``line_bend_min_span`` (a start mid-row, a short row) there is no
        bend; at any span it must show in the rows seen before the last BEND_HOLDOUT_M too
        (``_bend_held``). Otherwise the line is straight: on the parabola's tangent there (no
        lag behind a bend or the odometry's yaw drift) where the rows span ``line_curve_span``
        or the parabola read a bend the other tests did not confirm; else (a short row read
        straight) through the rows of the last ``line_distance``, less noisy than the tangent.
        Doubtful (None) when the line lies more than ``line_max_offset`` from the robot or
        ``line_max_heading_deg`` off its yaw. ``before``: only the rows seen before that point
        (``followed``: a row's end measured before, the headland's rows beyond it)."""
        segs = self.followed(pose, line_window(ep), ep.line_row_jump, before)
        curve = fit_row_curve(segs)
        if curve is None:
            return None, f"; no row line: {len(segs)} good rows on the ground"
        s0 = curve.along(pose[0], pose[1])
        x, y, h, kappa = curve.point(s0)
        long_span = curve.s_max - curve.s_min >= ep.line_curve_span
        # on a short span a bend is the row's when the rows seen turned with it: the segments'
        # own directions over the window (``direction_curvature``) turn the same way by at
        # least BEND_AGREEMENT of it (the U-Net's errors in the last metres before a straight
        # row's end bend a parabola over 4.5 m by up to 0.01 1/m). The robot's odometry path
        # was the test before: a robot still converging onto its row after a large start turns
        # its path either way (a 35 m right bend taken as straight: 11.4 cm off after the
        # halt; a straight row taken for a 78 m bend: 2.5 cm). Over a long span the parabola
        # resolves the bend alone (the directions read 0.45-0.95 of a true bend)
        bent = ep.line_max_radius > 0 and abs(kappa) * ep.line_max_radius >= 1.0
        # a bend needs the rows to span line_bend_min_span: over the 1.7 m of a start mid-row
        # both tests bent a straight row to R 19 m (9.2 cm after the halt); a 25 m bend's
        # sagitta over 1.5 m is 1.1 cm, the U-Net rows' own noise
        bent = bent and curve.s_max - curve.s_min >= ep.line_bend_min_span
        read_bent = bent
        if bent and not long_span:
            turn = direction_curvature(segs, curve.line)
            bent = turn * kappa > 0 and abs(turn) >= BEND_AGREEMENT * abs(kappa)
        if bent:
            bent = self._bend_held(pose, ep, before, kappa)
        if bent:
            # up to the farthest row point seen: the segments' farthest point or the row's
            # end in the exit's first frame (its raw end of row, never beyond the filtered
            # one). The filtered end alone (0.2-0.4 m too far: it lags) carried the parabola's
            # curvature error and false bends 0.4 m further (docs/sim.md "Long and curved
            # rows"); the raw end is where that frame saw the row end (docs/sim.md "Held-out
            # probes of 2026-12-15 16:30-17:45")
            line = RowLine(x, y, h, kappa, max(0.0, curve.s_max - s0, bend_to_end))
        elif long_span or read_bent:
            # a bend the rows' directions (sparse rows: few plants in view) or the older rows
            # did not confirm takes the tangent too: were it the row's, the chord through line_distance would lag its
            # direction at the robot by half its length (R -30 m, 6 m rows: 4.7 deg, 17-24 cm
            # after the halt); were it noise, the tangent is off by its slope error at the robot
            line = RowLine(x, y, h)
        else:
            short = self.followed(pose, ep.line_distance, ep.line_row_jump, before)
            chord = fit_row_line(short)
            if chord is None:
                return None, f"; no row line: {len(short)} good rows on the ground"
            line = RowLine(*chord.pose_at(chord.offset(pose[0], pose[1], 0.0)[0]))  # level with it
        _, e, herr = line.offset(*pose)
        if abs(e) > ep.line_max_offset or abs(herr) > math.radians(ep.line_max_heading_deg):
            return None, (f"; row line doubtful: robot {100 * e:+.1f} cm, "
                          f"{math.degrees(herr):+.1f} deg off it")
        return line, ""
