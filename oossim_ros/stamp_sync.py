"""Exact-time matching of several input streams by header stamp. Pure.

A node that needs inputs a, b, c of the same step keeps each until all slots hold the
same stamp, then processes that step. Older stamps than the last completed one are
dropped and counted (out of order); a repeat of the last completed stamp is reported
as a duplicate so the caller can re-send its cached output.
"""

from __future__ import annotations

from typing import Any


class StampSync:
    def __init__(self, slots: tuple[str, ...], max_pending: int = 1000):
        self.slots = slots
        self.max_pending = max_pending
        self._pending: dict[int, dict[str, Any]] = {}
        self.last_stamp: int | None = None
        self.stale = 0        # inputs older than the last completed step
        self.duplicates = 0   # inputs repeating the last completed step
        self.overflow = 0     # steps dropped because too many were pending

    def add(self, slot: str, stamp: int, value: Any) -> list[tuple[int, dict[str, Any]]]:
        """Insert one input; return the steps completed by it, oldest first."""
        if self.last_stamp is not None and stamp <= self.last_stamp:
            if stamp == self.last_stamp:
                self.duplicates += 1
                return [(stamp, {})]
            self.stale += 1
            return []
        self._pending.setdefault(stamp, {})[slot] = value
        done = []
        for s in sorted(self._pending):
            if len(self._pending[s]) == len(self.slots):
                done.append((s, self._pending.pop(s)))
        if done:
            self.last_stamp = done[-1][0]
            for s in [s for s in self._pending if s <= self.last_stamp]:
                del self._pending[s]
                self.stale += 1
        while len(self._pending) > self.max_pending:
            del self._pending[min(self._pending)]
            self.overflow += 1
        return done
