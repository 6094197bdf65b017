"""The controller's command latency of a plant: a FIFO of n control periods. Pure."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np


class LatencyFifo:
    """Items come out ``periods`` pushes after they went in (0: pass-through)."""

    def __init__(self, periods: int, fill: Any = None):
        if isinstance(periods, bool) or not isinstance(periods, (int, np.integer)) or periods < 0:
            raise ValueError(f'latency periods={periods!r} must be an integer >= 0')
        self.periods = int(periods)
        self._q: deque = deque()
        self.fill(fill)

    def fill(self, item: Any) -> None:
        self._q = deque([item] * self.periods)

    def fill_with(self, items: list) -> None:
        """Set the pending items (oldest first), exactly ``periods`` of them."""
        if len(items) != self.periods:
            raise ValueError(f'need {self.periods} items, got {len(items)}')
        self._q = deque(items)

    def push(self, item: Any) -> Any:
        """Append ``item`` and take the oldest (``item`` itself with 0 periods)."""
        self._q.append(item)
        return self._q.popleft()

    def append(self, item: Any) -> None:
        """Put the next item in (its period's output is taken later with ``pop``)."""
        self._q.append(item)

    def pop(self) -> Any:
        """The oldest item; RuntimeError if none is pending (taken before it went in)."""
        if not self._q:
            raise RuntimeError('latency FIFO is empty: a period advanced before its item')
        return self._q.popleft()

    def __len__(self) -> int:
        return len(self._q)

    def pending(self) -> list:
        return list(self._q)
