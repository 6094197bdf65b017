"""One topic's columns (log times, stamps, values) while a bag is read."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Columns:
    """Per-topic accumulator.

    Result arrays for the ``cap`` messages the message indexes announce are preallocated and
    filled in file order up to ``pos``; what does not fit (or comes after a piece that did
    not) goes to the lists and is concatenated by :meth:`result`.
    """
    type: str
    fixed: bool                    # a fixed-layout type: it has values
    header: bool                   # it has stamps
    width: int                     # values per message
    log: list = field(default_factory=list)
    stamp: list = field(default_factory=list)
    values: list = field(default_factory=list)
    first: tuple | None = None     # (log time, frame_id) of the earliest message seen
    slow: int = 0                  # messages decoded one by one
    slow_frames: set = field(default_factory=set)
    slow_sizes: set = field(default_factory=set)
    bad: int = 0                   # messages that could not be decoded
    bad_reason: str = ''
    cap: int = 0
    pos: int = 0
    spill: bool = False
    a_log: Any = None
    a_stamp: Any = None
    a_values: Any = None

    def see_first(self, log: int, frame: str) -> None:
        if self.first is None or log < self.first[0]:
            self.first = (log, frame)

    def room(self, m: int) -> slice | None:
        """A slice of the preallocated arrays for ``m`` more messages, or None."""
        if self.spill or self.pos + m > self.cap:
            self.spill = self.spill or m > 0
            return None
        if self.a_log is None:
            self.a_log = np.empty(self.cap, np.int64)
            if self.fixed or self.header:
                self.a_stamp = np.empty(self.cap, np.int64)
            if self.fixed:
                self.a_values = np.empty((self.cap, self.width))
        s = slice(self.pos, self.pos + m)
        self.pos += m
        return s

    def put(self, log: np.ndarray, stamp: np.ndarray | None, values: np.ndarray | None):
        s = self.room(len(log))
        if s is None:
            self.log.append(log)
            if stamp is not None:
                self.stamp.append(stamp)
            if values is not None:
                self.values.append(values)
            return
        self.a_log[s] = log
        if stamp is not None:
            self.a_stamp[s] = stamp
        if values is not None:
            self.a_values[s] = values

    def result(self, name: str, empty: np.ndarray) -> np.ndarray:
        """The column ``name`` ('log', 'stamp', 'values'), in file order."""
        arena = {'log': self.a_log, 'stamp': self.a_stamp, 'values': self.a_values}[name]
        parts = ([arena[:self.pos]] if arena is not None and self.pos else []) + \
            getattr(self, name)
        if not parts:
            return empty
        return parts[0] if len(parts) == 1 else np.concatenate(parts)
