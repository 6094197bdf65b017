"""Constant sample delay: at step k output the input of step k−µ. Pure."""

from __future__ import annotations

from collections import deque

import numpy as np


def delay_samples(delay_s: float, period_s: float) -> int:
    """µ = round(delay / T)."""
    return int(round(delay_s / period_s))


class DelayLine:
    """FIFO of µ samples. Before µ inputs arrived it outputs the first input
    (``fill='first'``: the system was in steady motion before t=0) or zeros."""

    def __init__(self, samples: int, fill: str = 'first'):
        if samples < 0:
            raise ValueError(f'delay samples must be >= 0, got {samples}')
        if fill not in ('first', 'zero'):
            raise ValueError(f"fill must be 'first' or 'zero', got {fill!r}")
        self.samples = samples
        self.fill = fill
        self._queue: deque[np.ndarray] = deque()

    def push(self, value: np.ndarray) -> np.ndarray:
        """Insert the input of step k and return the output of step k."""
        value = np.asarray(value, float)
        if not self._queue and self.samples > 0:
            prefill = value if self.fill == 'first' else np.zeros_like(value)
            self._queue.extend(prefill.copy() for _ in range(self.samples))
        self._queue.append(value.copy())
        return self._queue.popleft()
