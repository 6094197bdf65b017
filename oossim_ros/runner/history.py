"""Bounded histories of wall-clock figures (the stepper's loop latencies and tick times):
the last ``size`` values, for percentiles at the end of a run of any length. Pure."""

from __future__ import annotations

from collections import deque

import numpy as np


class Window:
    """The last ``size`` values appended."""

    def __init__(self, size: int = 10000):
        self._values: deque[float] = deque(maxlen=size)

    def append(self, value: float) -> None:
        self._values.append(value)

    def __len__(self) -> int:
        return len(self._values)

    def array(self) -> np.ndarray:
        return np.array(self._values)


class BoundedMap(dict):
    """A dict that forgets its oldest insertions beyond ``size`` entries."""

    def __init__(self, size: int = 1000):
        super().__init__()
        self.size = size

    def __setitem__(self, key, value) -> None:
        super().__setitem__(key, value)
        if len(self) > self.size:
            del self[next(iter(self))]
