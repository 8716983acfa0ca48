"""Keep following the same row over frames: a gated filter on the followed row's line.

The triangle scan decides every frame on its own; when two rows are about equally central its
choice can flip between them from one frame to the next. ``RowTracker`` holds the row being
followed as a line (its x at the top, y = 0, and at the bottom, y = H - 1, of the scan space)
with a scalar Kalman filter on each end (constant position, process noise ``process_px`` per
frame, measurement noise ``measurement_px``). Each frame:

1. the frame's own row is accepted when both of its ends lie within ``gate_px`` of the track;
2. otherwise the mask is searched again near the tracked line (both ends within
   ``search_px``); the strongest line there is the measurement when its line score reaches
   ``min_score_ratio`` of the frame's row (the same row is still there, only less central) or,
   for an *established* track (the frame's own scan confirmed it in ``hold_after`` consecutive
   frames, and no frame since lost it: frames in which the re-search found it keep it
   established) whose re-found line lies nearer the image centre than the frame's row
   at both ends, of the smaller of that row's and the track's own line score (a row with gaps
   beside a dense neighbour: the scan's anchor band took the neighbour), or,
   when the frame's scan found no row (its anchor band held another row's part, e.g. a
   neighbour bending towards the centre beyond the row's end, and that one's line had no
   contrast), of the track's last line score, with the line contrast the scan asks of its own
   rows;
3. otherwise the tracked row is no longer in view: after ``switch_after`` such frames (default
   1) whose own row lies elsewhere, the track moves to that row (the robot really is at another
   row); until then the output row is invalid (nothing is extrapolated). After ``max_coast``
   frames without any row the track ends.

When no anchor band holds a row (shifts = 3: the row ends ahead), the line the scan found from
its fallback anchor is never a row on its own; it continues the track when it lies within the
gate (the lower part of the row being followed, up to the end-of-row trigger). The track ends on
``reset()`` (the ``~reset`` service between rows) and at the end of a row (after the frame whose
end-of-row filter fires). The tracked row is what the controller steers by; the frame's own scan
stays in the detection's ``raw_*`` fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .. import SCAN_SIZE
from ..params import check, param
from .detection import RowDetection
from .scan import SHIFTS_ALL_FAILED, ScanParams, _refine, line_confidences


@dataclass(frozen=True)
class TrackParams:
    """Row-tracking parameters (scan-space pixels, frames)."""

    gate_px: float = param(40.0, "a frame's row continues the track when both its ends lie this "
                                 "close to the track", "px", lo=0.0, lo_open=True)
    search_px: float = param(36.0, "re-scan both ends of the tracked line this far around it when "
                                   "the frame's row lies elsewhere", "px", lo=0.0, lo_open=True)
    search_step_px: float = param(3.0, "grid step of that re-scan", "px", lo=0.0, lo_open=True)
    min_score_ratio: float = param(0.6, "the re-scanned line needs this share of the frame row's "
                                        "line score", "-", lo=0.0, hi=1.0, lo_open=True)
    process_px: float = param(8.0, "process noise per frame (how far a row may move)", "px",
                              lo=0.0, lo_open=True)
    measurement_px: float = param(4.0, "measurement noise of a row's end", "px", lo=0.0,
                                  lo_open=True)
    switch_after: int = param(1, "frames whose row lies elsewhere while the tracked row is not "
                                 "found near the track before the track moves there", "frames", lo=1)
    max_coast: int = param(5, "frames without a row before the track ends", "frames", lo=0)
    refine_px: float = param(4.0, "refit band of a re-scanned row (as the scan's refine_px)", "px",
                             lo=0.0)
    hold_after: int = param(15, "an established track: the frame's own scan confirmed it in this "
                                "many consecutive frames (re-found frames since keep it, a lost "
                                "frame ends it); re-found nearer the image centre than "
                                "a frame's row elsewhere (both ends), it needs min_score_ratio of "
                                "the smaller of that row's and its own line score (a followed row "
                                "with gaps beside a dense neighbour); 0: never", "frames", lo=0)

    def __post_init__(self):
        check(self)


_SAMPLE_ROWS = np.arange(0, SCAN_SIZE, 4, dtype=np.int32)


def search_line(mask: np.ndarray, top_x: float, bottom_x: float, half_width: float,
                step: float) -> tuple[float, float, float]:
    """Strongest straight line near (top_x at y = 0, bottom_x at y = H - 1): (top, bottom, line sum).

    Both ends range over +-half_width in steps of ``step``; the line sum is over every 4th image
    row, scaled to the full height (comparable with the scan's ``line_score``).
    """
    offs = np.arange(-half_width, half_width + 1e-6, step, dtype=np.float32)
    tops = top_x + offs
    bots = bottom_x + offs
    t = (_SAMPLE_ROWS / (SCAN_SIZE - 1)).astype(np.float32)
    # x(y) for every (top, bottom) pair: T x B x rows
    xs = tops[:, None, None] * (1 - t)[None, None, :] + bots[None, :, None] * t[None, None, :]
    xi = np.rint(xs).astype(np.int64)
    inside = (xi >= 0) & (xi < SCAN_SIZE)
    np.clip(xi, 0, SCAN_SIZE - 1, out=xi)
    vals = mask[_SAMPLE_ROWS[None, None, :], xi] * inside
    sums = vals.sum(axis=2) * (SCAN_SIZE / len(_SAMPLE_ROWS))
    i, j = np.unravel_index(int(np.argmax(sums)), sums.shape)
    return float(tops[i]), float(bots[j]), float(sums[i, j])


class RowTracker:
    """Gated filter on the followed row's line; ``update(mask, det)`` returns the tracked row."""

    def __init__(self, params: TrackParams | None = None, scan: ScanParams | None = None):
        self.params = params or TrackParams()
        self.scan = scan or ScanParams()  # the confidence of a row re-found near the track
        self.reset()

    def reset(self) -> None:
        self.state: np.ndarray | None = None   # [top_x, bottom_x]
        self.var = np.zeros(2)
        self.misses = 0
        self.elsewhere = 0
        self.age = 0
        self.score = 0.0                       # line sum of the last measurement
        self.confirmed = 0                     # consecutive frames the frame's scan confirmed it
                                               # (held, not counted, through re-found frames
                                               # once established)

    @property
    def active(self) -> bool:
        return self.state is not None

    def _start(self, det: RowDetection) -> None:
        self.state = np.array([det.anchor_x, det.bottom_x], float)
        self.var = np.full(2, self.params.measurement_px ** 2)
        self.misses = self.elsewhere = 0
        self.age = 1
        self.score = float(det.line_score)
        self.confirmed = 1

    def _within(self, top: float, bottom: float, gate: float) -> bool:
        return abs(top - self.state[0]) <= gate and abs(bottom - self.state[1]) <= gate

    def _correct(self, top: float, bottom: float) -> None:
        r2 = self.params.measurement_px ** 2
        k = self.var / (self.var + r2)
        self.state = self.state + k * (np.array([top, bottom]) - self.state)
        self.var = (1 - k) * self.var
        self.misses = self.elsewhere = 0
        self.age += 1

    def update(self, mask: np.ndarray | None, det: RowDetection) -> RowDetection:
        """The tracked row for this frame (``det`` is the frame's own scan, end-of-row filtered)."""
        out = self._update(mask, det)
        if det.eor_detected:
            self.reset()  # the end of the row: the next row starts a new track
        return out

    def _refind(self, mask: np.ndarray, det: RowDetection) -> tuple | None:
        """The tracked row searched again near the track: (top, bottom, confidence, line sum)
        or None. Beside a row elsewhere it needs ``min_score_ratio`` of that row's line sum, in
        a frame whose scan found no row that share of the track's last line sum, and either way
        the scan's own validity (line contrast >= ``ScanParams.min_confidence``): the row being
        followed is still there, as strong, only the scan's anchor missed it. (A line of no
        contrast dragged along by the search held a track for seconds while the frame's scan
        saw the true row: no switch, no row to acquire.)"""
        p = self.params
        top, bottom, score = search_line(mask, self.state[0], self.state[1], p.search_px,
                                         p.search_step_px)
        ref = det.line_score if det.valid else self.score
        if (det.valid and p.hold_after > 0 and self.confirmed >= p.hold_after
                and self.score > 0 and self._more_central(top, bottom, det)):
            # an established track nearer the centre than the frame's row: the scan's anchor
            # band took a neighbour (heldout_gaps_weeds seed 201: 30 % gaps, the followed row
            # re-found at 207 beside the neighbour's 381, its own last 183; the track had moved
            # onto the neighbour and the robot after it). A track begun in a turn's sweep is no
            # established one: it still moves (the re-acquisition after headland turns)
            ref = min(ref, self.score)
        if not (ref > 0 and score >= p.min_score_ratio * ref):
            return None
        if p.refine_px > 0:
            fit = _refine(mask, top, bottom, p.refine_px)
            if fit is not None and self._within(fit[0], fit[1], p.search_px + p.refine_px):
                top, bottom = fit
        # its own confidence, not the frame row's (often a weak line elsewhere); a line without
        # the contrast the scan asks of a row is no row: it holds no track against the frame's
        contrast, conf = line_confidences(mask, top, bottom, det.shifts, self.scan)
        if contrast < self.scan.min_confidence:
            return None
        return top, bottom, conf, score

    @staticmethod
    def _more_central(top: float, bottom: float, det: RowDetection) -> bool:
        """The line (top x at y = 0, bottom x at y = H - 1) lies nearer the image's centre
        column than ``det``'s row at both ends."""
        c = float(det.width) / 2.0  # the lateral offset's centre (RowDetection)
        return abs(top - c) < abs(det.anchor_x - c) and abs(bottom - c) < abs(det.bottom_x - c)

    def _update(self, mask: np.ndarray | None, det: RowDetection) -> RowDetection:
        p = self.params
        raw = dict(raw_valid=bool(det.valid),
                   raw_anchor_x=det.anchor_x if det.valid else det.raw_anchor_x,
                   raw_bottom_x=det.bottom_x if det.valid else det.raw_bottom_x)
        # the line a scan found from its fallback anchor (no band held a row: the row ends
        # ahead) counts only as the continuation of the followed row, inside the gate
        ending = (not det.valid and det.shifts == SHIFTS_ALL_FAILED
                  and math.isfinite(det.raw_anchor_x) and math.isfinite(det.raw_bottom_x))
        if self.state is None:
            if not det.valid:
                return replace(det, tracked=False, **raw)
            self._start(det)
            return replace(det, tracked=True, **raw)
        self.var = self.var + p.process_px ** 2  # predict: the row may have moved
        meas = None
        own = det.valid and self._within(det.anchor_x, det.bottom_x, p.gate_px)
        if own:
            meas = (det.anchor_x, det.bottom_x, det.confidence, det.line_score)
        elif ending and self._within(det.raw_anchor_x, det.raw_bottom_x, p.gate_px):
            meas = (det.raw_anchor_x, det.raw_bottom_x, det.confidence, det.line_score)
        elif mask is not None and (det.valid or det.shifts != SHIFTS_ALL_FAILED):
            # a row elsewhere, or none (the scan's anchor on another row's part, a line without
            # contrast): is the tracked one still there?
            meas = self._refind(mask, det)
        if meas is None:
            self.misses += 1
            self.confirmed = 0  # lost in this frame: no longer established
            self.elsewhere = self.elsewhere + 1 if det.valid else 0
            if det.valid and self.elsewhere >= p.switch_after:
                self._start(det)  # the robot is at another row now
                return replace(det, tracked=True, **raw)
            if self.misses > p.max_coast:
                self.reset()
            invalid = RowDetection.invalid(shifts=det.shifts, width=det.width, height=det.height,
                                           anchor_score=det.anchor_score)
            return replace(invalid, eor_raw=det.eor_raw, eor_filtered=det.eor_filtered,
                           eor_detected=det.eor_detected, line_score=det.line_score,
                           confidence=det.confidence, tracked=False, **raw)
        self._correct(meas[0], meas[1])
        self.score = float(meas[3])
        if own:
            self.confirmed += 1
        elif self.confirmed < p.hold_after:
            # a young track re-found is not confirmed: its count starts again. An established one
            # stays established while the re-search finds it with the scan's contrast: a
            # followed row in the robot's shadow at dusk scored 287 -> 140 over 14 re-found
            # frames beside the scan's weak cross line, then a sunlit neighbour of 427 took the
            # track and the robot (fuzz scenario heavy, seed 1000). A lost frame ends it (above).
            self.confirmed = 0
        top, bottom = float(self.state[0]), float(self.state[1])
        out = RowDetection.from_points(top, 0.0, bottom, float(det.height - 1), width=det.width,
                                       height=det.height, shifts=det.shifts, eor_raw=det.eor_raw,
                                       anchor_score=det.anchor_score, line_score=det.line_score,
                                       confidence=float(meas[2]), tracked=True, **raw)
        out.eor_filtered, out.eor_detected = det.eor_filtered, det.eor_detected
        return out


def sequence_stats(bottoms: list[float], jump_px: float = 100.0) -> dict:
    """Flips and jitter of a row's bottom point over consecutive frames (nan = no row).

    ``jumps``: frame pairs (both with a row) whose bottom points differ by more than jump_px;
    ``median_step_px`` / ``p95_step_px``: the frame-to-frame change; ``frames_with_row``.
    """
    b = np.asarray(bottoms, float)
    both = np.isfinite(b[1:]) & np.isfinite(b[:-1])
    steps = np.abs(np.diff(b))[both]
    return {"frames": int(b.size), "frames_with_row": int(np.isfinite(b).sum()),
            "pairs": int(both.sum()), "jumps": int((steps > jump_px).sum()),
            "median_step_px": float(np.median(steps)) if steps.size else math.nan,
            "p95_step_px": float(np.percentile(steps, 95)) if steps.size else math.nan}
