"""End-of-row tracking over an image sequence: complementary filter and exit trigger (Sec. IV-C)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .. import SCAN_SIZE
from .detection import RowDetection


@dataclass(frozen=True)
class EorParams:
    """End-of-row filter parameters."""

    alpha: float = 0.8            # complementary filter weight of the previous EOR [0, 1)
    band_start: float = 0.4       # exit band [band_start*H, band_end*H]: [2h, 3h] for s = 0.2
    band_end: float = 0.6
    reset_after: int = 5          # frames with n = 0 after which the filter forgets [frames]

    def __post_init__(self):
        if not 0.0 <= self.alpha < 1.0:
            raise ValueError(f"alpha must be in [0, 1), got {self.alpha}")
        if not 0.0 <= self.band_start < self.band_end <= 1.0:
            raise ValueError("need 0 <= band_start < band_end <= 1")
        if self.reset_after < 1:
            raise ValueError(f"reset_after must be >= 1, got {self.reset_after}")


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
