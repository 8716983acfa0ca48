"""End-of-row tracking over an image sequence: complementary filter and exit trigger (Sec. IV-C)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .. import SCAN_SIZE
from ..params import ParamError, check, param
from .detection import RowDetection


@dataclass(frozen=True)
class EorParams:
    """End-of-row filter and exit band. The band is owned here: the detector sets a CropRow's
    ``eor_detected`` from it, and the row-end state machine acts on that flag."""

    alpha: float = param(0.8, "complementary filter weight a of the previous EOR", "-",
                         lo=0.0, hi=1.0, hi_open=True, tunable=True)
    band_start: float = param(0.4, "exit band start; [0.4, 0.6] = [2h, 3h] for s = 0.2",
                              "fraction of H", lo=0.0, hi=1.0, hi_open=True, tunable=True)
    band_end: float = param(0.6, "exit band end (> band start)", "fraction of H", lo=0.0,
                            hi=1.0, lo_open=True, tunable=True)
    reset_after: int = param(5, "frames with n = 0 after which the filter forgets its value",
                             "frames", lo=1)

    def __post_init__(self):
        check(self)
        if not self.band_start < self.band_end:
            raise ParamError("band_end", f"must be > band_start ({self.band_start}), "
                                         f"got {self.band_end}")


class EndOfRowFilter:
    """EOR_k = a*EOR_(k-1) + (1-a)*EOR_new over frames whose anchor ROI was shifted (n >= 1).

    ``update`` fills a detection's ``eor_filtered`` and ``eor_detected`` (the filtered EOR lies in
    the exit band). Call ``reset`` between rows.
    """

    def __init__(self, params: EorParams | None = None):
        self.params = params or EorParams()
        self.reset()

    def reset(self) -> None:
        self.value = math.nan
        self._quiet_frames = 0

    @property
    def band(self) -> tuple[float, float]:
        return self.params.band_start * SCAN_SIZE, self.params.band_end * SCAN_SIZE

    def update(self, det: RowDetection) -> RowDetection:
        raw = det.eor_raw
        if det.shifts >= 1 and math.isfinite(raw):
            self._quiet_frames = 0
            a = self.params.alpha
            self.value = raw if not math.isfinite(self.value) else a * self.value + (1 - a) * raw
        else:
            self._quiet_frames += 1
            if self._quiet_frames >= self.params.reset_after:
                self.value = math.nan
        lo, hi = self.band
        det.eor_filtered = self.value
        det.eor_detected = bool(math.isfinite(self.value) and lo <= self.value <= hi)
        return det
