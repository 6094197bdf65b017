"""Exact-time matching of several input streams by header stamp. Pure.

A node that needs inputs a, b, c of the same step keeps each until all slots hold the
same stamp, then processes that step. Inputs older than the last completed step are
dropped and counted (``stale``; ``duplicates`` those repeating it). A step re-sent in
full (every slot again, within the last ``REMEMBERED`` steps) is reported once as a
repeat, so the caller answers it from its cache: a re-sent step is answered once, not
once per input.
"""

from __future__ import annotations

from collections import deque
from typing import Any

REMEMBERED = 64          # completed steps a re-send can still be answered for


class StampSync:
    def __init__(self, slots: tuple[str, ...], max_pending: int = 1000):
        self.slots = slots
        self._n = len(slots)
        self.max_pending = max_pending
        self._pending: dict[int, dict[str, Any]] = {}
        self._recent: deque[int] = deque(maxlen=REMEMBERED)
        self._repeats: dict[int, set[str]] = {}
        self.last_stamp: int | None = None
        self.stale = 0        # inputs older than the last completed step
        self.duplicates = 0   # inputs repeating the last completed step
        self.overflow = 0     # steps dropped because too many were pending

    def add(self, slot: str, stamp: int, value: Any) -> list[tuple[int, dict[str, Any]]]:
        """Insert one input; return the step it completes ([] or [(stamp, values)]) or,
        for the last input of a full re-send, [(stamp, {})]."""
        last = self.last_stamp
        if last is not None and stamp <= last:
            if stamp == last:
                self.duplicates += 1
            else:
                self.stale += 1
            return self._repeat(slot, stamp)
        if self._n == 1 and not self._pending:      # one slot: complete at once
            self.last_stamp = stamp
            self._recent.append(stamp)
            return [(stamp, {slot: value})]
        pending = self._pending.get(stamp)
        if pending is None:
            pending = self._pending[stamp] = {}
            if len(self._pending) > self.max_pending:
                del self._pending[min(self._pending)]
                self.overflow += 1
        pending[slot] = value
        if len(pending) < self._n:
            return []
        del self._pending[stamp]
        if self._pending:
            for older in [s for s in self._pending if s < stamp]:   # can never complete now
                del self._pending[older]
                self.stale += 1
        self.last_stamp = stamp
        self._recent.append(stamp)
        return [(stamp, pending)]

    def _repeat(self, slot: str, stamp: int) -> list[tuple[int, dict[str, Any]]]:
        if stamp not in self._recent:
            return []
        got = self._repeats.setdefault(stamp, set())
        got.add(slot)
        if len(got) < self._n:
            if len(self._repeats) > REMEMBERED:
                del self._repeats[min(self._repeats)]
            return []
        del self._repeats[stamp]
        return [(stamp, {})]
