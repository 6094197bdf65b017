"""In-process delivery: messages handed from publisher to subscribers of one process in
publish order (a FIFO drained by the caller's loop, so a callback that publishes never
recurses into the next step). Pure: the pure loop carries fields on it, the composed
process its messages (``ros.intra_process``)."""

from __future__ import annotations

from collections import deque
from typing import Any, Callable

Callback = Callable[[Any], None]


class LocalBus:
    def __init__(self):
        self._subs: dict[str, list[Callback]] = {}
        self._queue: deque[tuple[str, Any]] = deque()
        self.delivered = 0

    def subscribe(self, topic: str, callback: Callback) -> None:
        self._subs.setdefault(topic, []).append(callback)

    def subscribers(self, topic: str) -> int:
        return len(self._subs.get(topic, ()))

    def publish(self, topic: str, message: Any) -> None:
        """Queue ``message`` for every subscriber of ``topic`` (none: dropped)."""
        if topic in self._subs:
            self._queue.append((topic, message))

    @property
    def pending(self) -> int:
        return len(self._queue)

    def drain(self, limit: int | None = None) -> int:
        """Deliver queued messages (and what their callbacks publish) until none is left,
        or ``limit`` of them; returns how many were delivered."""
        n, q, subs = 0, self._queue, self._subs
        while q and (limit is None or n < limit):
            topic, message = q.popleft()
            for cb in subs[topic]:
                cb(message)
            n += 1
        self.delivered += n
        return n
