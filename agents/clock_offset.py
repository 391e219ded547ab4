"""How far a leader's clock is from ours, from the pose stream's own exchange.

Every m2m pose carries its sender's clock (`t`). To know how old a pose is,
the follower needs the leader's clock minus its own: the offset. NTP's four
times give it without trusting either clock: the follower's `subscribe`
leaves at t1 (its clock), the leader hears it at t2 (the leader's) and echoes
both in the poses it sends, one of which leaves at t3 (the pose's `t`) and
arrives at t4 (ours). Then

    offset = ((t2 - t1) + (t3 - t4)) / 2,   delay = (t4 - t1) - (t3 - t2)

exactly when the two legs take equally long, and within half their difference
otherwise. The estimate is the median of the last exchanges, so one slow
datagram does not move it. A sample more than JUMP_S away from the estimate is
a clock that was stepped (NTP, a GNSS time fix, a reboot): it is logged, and
the estimate is replaced only after CONFIRM samples agree on the new value;
until then `settled` is False and the follower must not use any pose.
"""

from __future__ import annotations

import logging
import statistics
from collections import deque

log = logging.getLogger(__name__)

WINDOW = 16  # exchanges; one a second while following
JUMP_S = 1.0
CONFIRM = 3
AGREE_S = 0.2  # the confirming samples lie this close together
MAX_DELAY_S = 2.0  # a round trip slower than this says nothing useful about the offset


class ClockOffset:
    """The leader's clock minus the follower's, in seconds."""

    def __init__(self, leader: str = "the leader") -> None:
        self.leader = leader
        self.offset_s: float | None = None
        self.jumps = 0
        self.rejected = 0
        self._samples: deque[float] = deque(maxlen=WINDOW)
        self._candidates: list[float] = []

    @property
    def settled(self) -> bool:
        """An estimate exists and no jump is being re-estimated."""
        return self.offset_s is not None and not self._candidates

    def add(self, t1: float, t2: float, t3: float, t4: float) -> None:
        """One exchange: subscribe sent (t1, ours), heard (t2, theirs); pose sent (t3,
        theirs), received (t4, ours)."""
        delay = (t4 - t1) - (t3 - t2)
        if not -0.01 <= delay <= MAX_DELAY_S:
            self.rejected += 1  # impossible or useless (a clock moved mid-exchange)
            return
        offset = ((t2 - t1) + (t3 - t4)) / 2.0
        if self.offset_s is not None and abs(offset - self.offset_s) > JUMP_S:
            self._jumped(offset)
            return
        self._candidates.clear()  # a one-off: the old estimate still holds
        self._samples.append(offset)
        self.offset_s = statistics.median(self._samples)

    def _jumped(self, offset: float) -> None:
        assert self.offset_s is not None
        if not self._candidates:
            self.jumps += 1
            log.warning(
                "clock offset to %s jumped by %.2f s (from %.3f s): re-estimating; "
                "its poses are not used meanwhile",
                self.leader,
                offset - self.offset_s,
                self.offset_s,
            )
        self._candidates.append(offset)
        del self._candidates[:-CONFIRM]
        recent = self._candidates
        if len(recent) == CONFIRM and max(recent) - min(recent) <= AGREE_S:
            self._samples.clear()
            self._samples.extend(recent)
            self.offset_s = statistics.median(self._samples)
            self._candidates.clear()
            log.warning("clock offset to %s re-estimated: %.3f s", self.leader, self.offset_s)
