"""The detected central crop row: one result type shared by every detector, the metric and ROS."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .. import SCAN_SIZE


@dataclass
class RowDetection:
    """Central crop row in scan-space pixels (x right, y down, W = H = 512).

    ``anchor`` is A on the top edge of the (possibly shifted) anchor ROI geometry, ``bottom`` is
    P_r on the bottom edge. ``theta`` is the angle of A->P_r to the vertical, positive when the
    bottom end lies right of the top end; ``lateral_offset_px`` is P_r.x - W/2.
    """

    valid: bool = False
    anchor_x: float = math.nan
    anchor_y: float = 0.0
    bottom_x: float = math.nan
    bottom_y: float = float(SCAN_SIZE - 1)
    heading_error_rad: float = math.nan
    lateral_offset_px: float = math.nan
    shifts: int = 0
    eor_detected: bool = False
    eor_raw: float = math.nan
    eor_filtered: float = math.nan
    anchor_score: float = 0.0
    line_score: float = 0.0
    confidence: float = 0.0
    width: int = SCAN_SIZE
    height: int = SCAN_SIZE
    # Row tracking (perception.tracking): ``tracked`` when this row continues the followed row's
    # track; raw_*: the frame's own scan (what the triangle scan alone found in this frame).
    tracked: bool = False
    raw_valid: bool = False
    raw_anchor_x: float = math.nan
    raw_bottom_x: float = math.nan

    @property
    def heading_error_deg(self) -> float:
        return math.degrees(self.heading_error_rad)

    @property
    def lateral_offset_norm(self) -> float:
        """Lateral offset normalised by half the width, clipped to [-1, 1] (nan when invalid)."""
        if not math.isfinite(self.lateral_offset_px):
            return math.nan
        return max(-1.0, min(1.0, self.lateral_offset_px / (self.width / 2.0)))

    @classmethod
    def invalid(cls, shifts: int = 0, width: int = SCAN_SIZE, height: int = SCAN_SIZE,
                anchor_score: float = 0.0) -> RowDetection:
        return cls(valid=False, shifts=shifts, width=width, height=height,
                   bottom_y=float(height - 1), anchor_score=anchor_score)

    @classmethod
    def from_points(cls, anchor_x: float, anchor_y: float, bottom_x: float, bottom_y: float,
                    width: int = SCAN_SIZE, height: int = SCAN_SIZE, **kw) -> RowDetection:
        """Build a valid detection from the two end points of the row segment."""
        theta = math.atan2(bottom_x - anchor_x, max(bottom_y - anchor_y, 1e-9))
        return cls(valid=True, anchor_x=float(anchor_x), anchor_y=float(anchor_y),
                   bottom_x=float(bottom_x), bottom_y=float(bottom_y), heading_error_rad=theta,
                   lateral_offset_px=float(bottom_x) - width / 2.0, width=width, height=height, **kw)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["heading_error_deg"] = self.heading_error_deg
        d["lateral_offset_norm"] = self.lateral_offset_norm
        return d
