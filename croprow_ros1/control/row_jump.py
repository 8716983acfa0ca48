"""Row-jump guard: a good row that lies another row away from the followed one is not followed.

Through a gap of the followed row the scan and the tracker can take a neighbour about as
central; judged on its own each such row is good, and a robot that follows it turns across the
crop (docs/sim.md "Held-out probes of 2026-12-15 16:30-17:45": 19 deg onto the neighbour). The
guard compares each good row's lateral offset on the ground at base_link with the followed
row's. Pure Python; the state machine decides when it is armed (FOLLOWING, or a SAFE_STOP that
would resume FOLLOWING) and clears the reference when the row is done or an exit starts.
"""

from __future__ import annotations

import math


class RowJumpGuard:
    """The followed row's lateral offset at base_link [m] (the last good row's) and since when
    [s] this row has been followed; ``problem`` judges a new row against them."""

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        """No followed row: the next good row starts a new reference."""
        self.reference: float | None = None
        self.since = math.inf

    def follow(self, lateral: float, now: float) -> None:
        """A good row followed at ``now`` with its line ``lateral`` [m] from base_link."""
        if self.reference is None:
            self.since = now
        self.reference = lateral

    def problem(self, lateral: float | None, now: float, max_jump: float, after: float) -> str:
        """Why a good row ``lateral`` [m] from base_link is another row ('' when it is not):
        farther from base_link than the followed row by more than ``max_jump`` [m], from
        ``after`` [s] after this row's first good row. A row nearer base_link than the followed
        one is the row under the robot (a start that converged onto the neighbour first) and
        passes, as does a row off the ground (None); ``max_jump`` <= 0 turns the guard off."""
        ref = self.reference
        if max_jump <= 0.0 or ref is None or now - self.since < after or lateral is None:
            return ""
        if abs(lateral - ref) <= max_jump or abs(lateral) <= abs(ref):
            return ""
        return (f"row {abs(lateral - ref):.2f} m from the followed one at base_link "
                f"(> row_jump_max {max_jump:g} m): another row")
