"""When the plant steps: one clock per timing mode, and the protective stop's. Pure.

The stepper (``plant_stepper.PlantStepper``) holds the plant's state k and the commands
applied so far (0 .. c−1); its clock decides when the next command is applied and the
physics advances:

* ``LockstepClock``: a command is applied in stamp order. The physics of period k → k+1
  needs the command of period k − L only (the plant's latency FIFO), so with
  ``pipeline_depth`` d ≤ L state k+1 is computed once the commands up to k − d are in:
  d + 1 steps are in flight and the data are those of d = 0. A command missing for
  ``lockstep_timeout`` gets its state re-sent (at most ``lockstep_max_retries`` times),
  then the held command stands in (a miss).
* ``RealtimeClock``: state k is due at t0 + k·T (monotonic). A tick runs every due step,
  at most ``realtime_max_catchup`` of them (beyond: an overrun, the rest skipped and t0
  moved on). Playout point A (``playout_periods``): at step j the plant applies the
  command stamped j − A, or the newest before it if that has not come (``held_commands``);
  the delay channel takes A off the configured delay, so the loop's delay is exact
  whenever the transport lag is below A·T.
* ``StopClock``: a protective stop while the loop is dead: the plant ramps to rest on its
  own, at the run's pace, until commands come back.
"""

from __future__ import annotations

import math
from typing import Protocol


class Clock(Protocol):
    def start(self, now: float) -> None: ...
    def on_command(self, j: int, cmd, now: float) -> None: ...
    def on_tick(self, now: float) -> None: ...
    def resume(self, now: float) -> None: ...


class LockstepClock:
    def __init__(self, stepper):
        self.s = stepper
        self._future: dict[int, list[float]] = {}   # commands past a missing one
        self._retries = 0

    def start(self, now: float) -> None:
        self._fill(now)

    def on_command(self, j: int, cmd, now: float) -> None:
        s = self.s
        if j < s.c:
            s.count('stale_commands')
            return
        if j > s.k:
            s.count('rejected_future')
            return
        if j > s.c:                      # one before it went missing: keep it
            self._future[j] = cmd
            return
        self._apply(j, cmd, j, now)

    def on_tick(self, now: float) -> None:
        s, cfg = self.s, self.s.cfg
        if now - s.last_progress < cfg.lockstep_timeout:
            return
        if self._retries < cfg.lockstep_max_retries:
            self._retries += 1
            s.count('lockstep_retries')
            s.sink.log('warning', f'no command for step {s.c}; re-sending it')
            s.sink.resend(s.c)
            s.last_progress = now
        else:
            s.count('lockstep_misses')
            s.sink.log('warning', f'step {s.c} advanced with the held command')
            self._apply(s.c, s.held, None, now)

    def _apply(self, j: int, cmd, cmd_step: int | None, now: float) -> None:
        s = self.s
        s.apply(j, cmd, cmd_step, now)
        while s.c in self._future:
            s.apply(s.c, self._future.pop(s.c), s.c, now)
        self._retries = 0
        self._fill(now)

    def _fill(self, now: float) -> None:
        """Advance as far as the applied commands and the depth allow."""
        s, n = self.s, self.s.cfg.total_steps
        while s.k < s.c + s.depth and (n is None or s.k < n):
            s.advance(now)

    def resume(self, now: float) -> None:
        s = self.s
        self._retries = 0
        if s.c <= s.k:
            s.sink.resend(s.c)
        self._fill(now)


class RealtimeClock:
    def __init__(self, stepper, playout: int):
        self.s, self.playout = stepper, playout
        self._t0 = 0.0
        self._received: dict[int, list[float]] = {}   # commands by step, not yet played
        self._newest: int | None = None

    def start(self, now: float) -> None:
        self._t0 = now

    def on_command(self, j: int, cmd, now: float) -> None:
        if self._newest is not None and j <= self._newest:
            self.s.count('stale_commands')
            return
        self._newest = j
        self._received[j] = cmd

    def _played(self, k: int):
        """(step, command) applied for the period k → k+1: the command stamped k − A, else
        the newest received before it, else the held one (step None)."""
        want = k - self.playout
        best = max((j for j in self._received if j <= want), default=None)
        if best is None:
            return None, self.s.held
        cmd = self._received[best]
        for j in [j for j in self._received if j < best]:
            del self._received[j]
        return best, cmd

    def on_tick(self, now: float) -> None:
        s = self.s
        T, bound = s.cfg.period, s.cfg.realtime_max_catchup
        due = int(math.floor((now - self._t0) / T + 1e-9))     # the state that is due
        n = due - s.k
        if n > bound:
            s.timing['overruns'] += 1
            s.timing['skipped_steps'] += n - bound
            self._t0 += (n - bound) * T
            n = bound
        for _ in range(max(n, 0)):
            if s.finished:
                return
            if now - (self._t0 + (s.k + 1) * T) > T:
                s.timing['late_steps'] += 1
            j, cmd = self._played(s.k)
            if j != s.k - self.playout:
                s.count('held_commands')
            if j is not None:
                s.command_steps[s.k + 1] = j
            s.apply(s.k, cmd, j if j != s.held_stamp else None, now)
            s.advance(now)

    def resume(self, now: float) -> None:
        s = self.s
        self._received.clear()
        self._newest = None
        self._t0 = now - s.k * s.cfg.period


class StopClock:
    def __init__(self, stepper, now: float, pace: float):
        self.s, self._t0, self._pace, self._steps = stepper, now, pace, 0

    def start(self, now: float) -> None: ...
    def on_command(self, j: int, cmd, now: float) -> None: ...
    def resume(self, now: float) -> None: ...

    def on_tick(self, now: float) -> None:
        s = self.s
        due = int((now - self._t0) / self._pace)
        n = min(due - self._steps, s.cfg.realtime_max_catchup)
        self._steps = max(self._steps, due - n) + max(n, 0)
        for _ in range(max(n, 0)):
            if s.finished:
                return
            while s.c <= s.k and not s.finished:   # commands still owed
                s.apply(s.c, s.held, None, now)
            if s.k >= (s.cfg.total_steps or math.inf):
                return
            s.advance(now)
