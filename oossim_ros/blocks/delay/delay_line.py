"""Sample delays of the facility's command (or measurement) path. Pure.

``DelayLine``: constant delay, at step k the input of step k−µ. ``DelayModel``: one input
and one output per step k, from a ``DelayConfig`` (ms and s; the model runs in samples,
x samples = round(x/T)): constant µ0 (``delay_ms``); time-varying µ(k) = µ0 + d(k),
|d| ≤ A (``variation_ms``: 'sine' or a bounded 'random' walk, ``variation_period``);
jitter 0…J samples (``jitter_ms``, ``jitter_kind``); loss with probability p
(``loss_probability``; Gilbert–Elliott bursts of mean ``loss_burst_length``).
Input j arrives at step j + µ(j) + jitter(j) unless lost; the output at step k is the
newest-stamped input arrived by k (an older arrival: ``reordered``; nothing newer:
``held``; before anything: the initial fill); ``last_delay`` = k − index of the output
sample. Random draws: independent streams spawned from ``seed``.
What each option models, and the semantics in full: docs/physics.md#delay-models
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque

import numpy as np

from oossim_ros.config.blocks import DelayConfig
from oossim_ros.config.schema import ParameterError


def delay_samples(delay_s: float, period_s: float) -> int:
    """µ = round(delay / T)."""
    return int(round(delay_s / period_s))


def _samples(ms: float, period_s: float) -> int:
    return int(round(ms * 1e-3 / period_s))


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


class _Draws:
    """Scalar draws from a Generator, taken in blocks (fast per step)."""

    def __init__(self, rng: np.random.Generator, normal: bool = False, block: int = 4096):
        self._rng, self._normal, self._block = rng, normal, block
        self._buf: list[float] = []
        self._i = 0

    def __call__(self) -> float:
        if self._i == len(self._buf):
            draw = self._rng.standard_normal if self._normal else self._rng.random
            self._buf, self._i = draw(self._block).tolist(), 0
        self._i += 1
        return self._buf[self._i - 1]


class DelayModel:
    """Delay channel with drift, jitter and loss (see the module docstring)."""

    def __init__(self, config: DelayConfig):
        c = self.config = config
        T = c.control_period
        self.delay, self.variation = _samples(c.delay_ms, T), _samples(c.variation_ms, T)
        self.variation_kind = c.variation_kind
        self.variation_period = max(2, int(round(c.variation_period / T)))
        self.variation_step = self.variation * math.sqrt(3.0 / self.variation_period)
        self.jitter, self.jitter_kind = _samples(c.jitter_ms, T), c.jitter_kind
        self.loss_probability, self.loss_burst_length = c.loss_probability, c.loss_burst_length
        p, L = self.loss_probability, self.loss_burst_length
        self.fill, self.seed = c.initial_fill, c.seed
        rv, rj, rl = (np.random.default_rng(s) for s in np.random.SeedSequence(self.seed).spawn(3))
        self._u_var, self._u_loss = _Draws(rv), _Draws(rl)
        self._u_jit = _Draws(rj, normal=self.jitter_kind == 'normal')
        self._to_bad = p / (L * (1 - p)) if L else 0.0
        self._to_good = 1.0 / L if L else 0.0
        self._bad = False
        self._walk = 0.0
        self._pending: dict[int, list[tuple[int, tuple[float, ...]]]] = {}
        self._out: tuple[float, ...] | None = None
        self._index = -1
        self.steps = 0
        self.lost = self.held = self.reordered = 0
        self.last_delay = self.delay
        self.last_index = -1
        self.last_mu = self.delay
        self.last_arrival: int | None = None
        self._target = self.delay
        self._arrived: dict[int, tuple[float, ...]] = {}   # arrived, not output yet (catching up)
        self._catching_up = False

    @classmethod
    def from_params(cls, **values) -> DelayModel:
        """The model of ``DelayConfig.from_values(values)`` (the schema's defaults)."""
        return cls(DelayConfig.from_values(values))

    def retune(self, delay: int, variation: int, jitter: int, loss_probability: float,
               loss_burst_length: float) -> None:
        """New settings (delay, variation, jitter in samples) from the next step
        (ParameterError, nothing changed, if the config refuses them). A new mean delay is
        reached one sample per step: a longer one holds the output a step at a time, a
        shorter one takes every other sample meanwhile, so no stretch of the input is
        repeated or left out; variation, jitter and loss (stochastic, no history to keep
        continuous) change at once."""
        ms = 1e3 * self.config.control_period
        self.config = dataclasses.replace(
            self.config, delay_ms=delay * ms, variation_ms=variation * ms, jitter_ms=jitter * ms,
            loss_probability=loss_probability, loss_burst_length=loss_burst_length)
        self._catching_up = self._catching_up or delay < self.delay
        self._target = int(delay)
        self.variation, self.jitter = int(variation), int(jitter)
        self.variation_step = self.variation * math.sqrt(3.0 / self.variation_period)
        self.loss_probability = self.config.loss_probability
        self.loss_burst_length = self.config.loss_burst_length
        p, L = self.loss_probability, self.loss_burst_length
        self._to_bad = p / (L * (1 - p)) if L else 0.0
        self._to_good = 1.0 / L if L else 0.0
        self._walk = min(max(self._walk, -variation), variation)
        if self.delay < self.variation:           # µ never below 0 on the way
            self.delay = self.variation

    @property
    def mu_min(self) -> int:
        return self.delay - self.variation

    @property
    def mu_max(self) -> int:
        return self.delay + self.variation + self.jitter

    def _mu(self, k: int) -> int:
        """Nominal (jitter-free) delay of the input sent at step k."""
        A = self.variation
        if A == 0:
            return self.delay
        if self.variation_kind == 'sine':
            return self.delay + int(round(A * math.sin(2 * math.pi * k / self.variation_period)))
        x = self._walk + self.variation_step * (2 * self._u_var() - 1)
        x = 2 * A - x if x > A else (-2 * A - x if x < -A else x)
        self._walk = min(max(x, -A), A)
        return self.delay + int(round(self._walk))

    def _extra(self) -> int:
        J = self.jitter
        if J == 0:
            return 0
        if self.jitter_kind == 'uniform':
            return min(int(self._u_jit() * (J + 1)), J)
        while True:
            x = 0.5 * J + 0.25 * J * self._u_jit()
            if -0.5 <= x < J + 0.5:
                return int(round(x))

    def _is_lost(self) -> bool:
        p = self.loss_probability
        if p == 0:
            return False
        u = self._u_loss()
        if not self.loss_burst_length:
            return u < p
        self._bad = (u >= self._to_good) if self._bad else (u < self._to_bad)
        return self._bad

    def push(self, value, step: int | None = None, shorten: int = 0) -> tuple[float, ...]:
        """Send the input of step k and return the output of step k. ``step``: k when
        steps may be missing in between (realtime: a node skips to the newest input);
        ``shorten``: samples taken off the delay this step (the transport's own lag),
        never below 0."""
        k = self.steps if step is None else step
        if self.delay != self._target:
            self.delay += 1 if self._target > self.delay else -1
        value = tuple(value.tolist()) if isinstance(value, np.ndarray) else tuple(value)
        if self._out is None:
            self._out = value if self.fill == 'first' else (0.0,) * len(value)
        mu = self.last_mu = self._mu(k)
        if shorten:
            mu = max(0, mu - shorten)
        extra = self._extra()
        if self._is_lost():
            self.lost += 1
            self.last_arrival = None
        else:
            self.last_arrival = k + mu + extra
            self._pending.setdefault(self.last_arrival, []).append((k, value))
        newest, out = self._index, self._out
        due = self._pending.pop(k, [])
        if k > self.steps:                 # steps skipped: what arrived meanwhile is due too
            for a in sorted(a for a in self._pending if a < k):
                due = self._pending.pop(a) + due
        for j, v in due:
            if j < self._index:
                self.reordered += 1
            elif j > self._index:
                self._arrived[j] = v
        if self._arrived:
            # after a shorter delay was set, the output catches up two samples a step
            limit = self._index + 2 if self._catching_up else math.inf
            ready = [j for j in self._arrived if j <= limit]
            if ready:
                newest = max(ready)
                out = self._arrived[newest]
                for j in [j for j in self._arrived if j <= newest]:
                    del self._arrived[j]
        if self._catching_up and k - max(newest, self._index) <= self._target:
            self._catching_up = False
        if newest > self._index:
            self._index, self._out = newest, out
        elif self._index >= 0:
            self.held += 1
        self.last_index = self._index
        self.last_delay = k - self._index if self._index >= 0 else mu
        self.steps = k + 1
        return self._out


def path_model(params: dict, prefix: str, seed: int) -> DelayModel:
    """The DelayModel of one path from delay_channel's parameters (``prefix`` '' for the
    command path, 'measurement_' for the measurement path)."""
    try:
        return DelayModel(DelayConfig.from_node(params, prefix, seed))
    except ParameterError as exc:
        path = prefix.rstrip('_') or 'command'
        raise ParameterError(f'delay_channel parameters ({path} path): {exc}') from exc
