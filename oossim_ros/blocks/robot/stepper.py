"""The robot plant's stepping: lockstep (sequential or pipelined), realtime on the wall
clock, re-sends, watchdog and protective stop. Pure (no ROS): the node feeds it commands
and clock ticks and publishes what it is told to through a ``StepperSink``.

Step k: the plant's state k is published; the command stamped k (computed by the loop
from state k) is the controller's input for the period k → k+1.

* lockstep: a command is applied in stamp order. The physics of period k → k+1 needs the
  command of period k − L only (``Plant.command`` feeds an L-period latency FIFO), so
  with ``pipeline_depth`` d ≤ L state k+1 is computed once the commands up to k − d are
  in: d + 1 steps are in flight and the data are those of d = 0, the sequential order.
  A command missing for ``lockstep_timeout`` gets its state re-sent (at most
  ``lockstep_max_retries`` times), then the held command stands in (a miss).
* realtime: state k is due at t0 + k·T (monotonic). A tick runs every due step with the
  newest command (``held_commands``: not the one computed for that step), at most
  ``realtime_max_catchup`` of them; beyond that it counts an overrun, leaves the rest
  out and moves t0 on by them (``skipped_steps``). A step run more than T after its due
  time counts as late.
* protective stop: no valid command for ``watchdog_timeout`` (not latched: resumes when
  commands come back) or a safety limit crossed (latched): the command becomes a ramp to
  rest and the plant steps on its own (lockstep: at the pace the run had).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.plant import Plant, PlantOutputs
from oossim_ros.blocks.robot.pushes import PushSchedule
from oossim_ros.blocks.robot.safety import SafetyLimits
from oossim_ros.blocks.twist_transport import com_to_sensor
from oossim_ros.wire import topics as t

TIMINGS = ('lockstep', 'realtime')


@dataclass(frozen=True)
class StepperConfig:
    period: float                    # T, s
    total_steps: int | None          # the run's length; None: until stopped
    timing: str = 'lockstep'
    pipeline_depth: int = 0          # lockstep: d, 0 = sequential, at most L
    lockstep_timeout: float = 0.2    # wall s without progress before a re-send
    lockstep_max_retries: int = 4
    watchdog_timeout: float = 1.0    # wall s without a valid command: protective stop
    realtime_max_catchup: int = 10   # realtime: most steps one tick may run


def _rotate(r: list[float], v: list[float]) -> list[float]:
    """R·v, R row-major (9)."""
    return [r[0] * v[0] + r[1] * v[1] + r[2] * v[2], r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
            r[6] * v[0] + r[7] * v[1] + r[8] * v[2]]


class StepperSink(Protocol):
    """What the stepper asks of its node."""

    def publish_state(self, k: int) -> None:
        """The plant is at state k for the first time: publish it."""

    def resend(self, k: int) -> None:
        """Publish state k again (the loop lost its command)."""

    def before_advance(self, k: int) -> None:
        """The physics is about to run the period k → k+1 (a step boundary)."""

    def step_done(self, k: int) -> None:
        """Step k − 1 is complete (its command applied, its state k published)."""

    def status_changed(self, k: int) -> None:
        """The protective stop started or ended at step k (see ``stop_cause``)."""

    def log(self, level: str, text: str) -> None:
        """A line for the log (level: info, warning, error)."""


class PlantStepper:
    def __init__(self, plant: Plant, pushes: PushSchedule, limits: SafetyLimits,
                 config: StepperConfig, sink: StepperSink,
                 initial_command: np.ndarray | None = None):
        c = config
        if c.timing not in TIMINGS:
            raise ValueError(f'timing must be one of {TIMINGS}, got {c.timing!r}')
        if not 0 <= c.pipeline_depth <= plant.latency_periods:
            raise ValueError(f'pipeline_depth={c.pipeline_depth} must be in [0, '
                             f'{plant.latency_periods}] (the plant\'s latency_periods L)')
        self.plant, self.pushes, self.limits, self.cfg, self.sink = plant, pushes, limits, c, sink
        self.period_ns = int(round(c.period * 1e9))
        self.depth = c.pipeline_depth if c.timing == 'lockstep' else 0
        self.k = 0                   # the plant's state (published)
        self.c = 0                   # commands 0 .. c−1 applied
        self.held = [0.0] * 6 if initial_command is None else \
            np.asarray(initial_command, float).tolist()
        self._held_stamp: int | None = None       # step of the last live command applied
        self.push = [0.0] * 6                     # external wrench of the last period
        self.out: PlantOutputs | None = None      # the current state's outputs
        self.contact = [0.0] * 6                  # contact wrench of the current state
        self._snapshots: dict[int, tuple[list[float], list[float]]] = {}
        self._com = plant.payload.com.tolist()    # mock-up COM in S: the command's lever
        self._future: dict[int, np.ndarray] = {}  # lockstep: commands past a missing one
        self._newest: tuple[int, np.ndarray] | None = None   # realtime: newest command
        self.command_steps: dict[int, int] = {}   # state -> step of the command that led there
        self.started = False
        self.stop_cause: str | None = None
        self.stop_latched = False
        self._stop_step = 0
        self._stop_t0 = self._stop_pace = 0.0
        self._stop_steps = 0
        self._retries = 0
        self._t0 = self._start_wall = self._last_progress = self._last_command = 0.0
        self._finish_wall: float | None = None     # when the last step was done
        self._sent_at: dict[int, float] = {}      # state -> wall time first sent
        self.latencies: list[float] = []          # state k sent -> command k in, s
        self.ticks: list[float] = []              # realtime tick times
        self.counters = dict(steps=0, lockstep_retries=0, lockstep_misses=0, held_commands=0,
                             protective_stops=0, resumes=0)
        self.timing = dict(late_steps=0, overruns=0, skipped_steps=0)

    # --- queries ----------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        n = self.cfg.total_steps
        return n is not None and self.k >= n and self.c >= n

    def stamp(self, k: int) -> int:
        return k * self.period_ns

    def step_of(self, stamp_ns: int) -> int | None:
        """The step of a stamp, None if it is not a multiple of T (another sample time)."""
        k, rest = divmod(stamp_ns, self.period_ns)
        return k if rest == 0 else None

    def command_step(self, k: int) -> int:
        """Step of the command the controller took for the period that ended at state k."""
        return self.command_steps.get(k, k - 1)

    def state_outputs(self, k: int) -> dict:
        """The plant's outputs of state k (the current state) by topic, fields in LAYOUTS
        order: the loop's inputs first (ft_sensor and tdpa wait for them), then the
        record (ground truth: contacts + push, joints, the applied command's age)."""
        o = self.out                             # of state k, as the stepper took it
        w, x, y, z = o.quaternion
        return {t.TCP_POSE: [*o.position, x, y, z, w], t.TCP_TWIST: o.twist,
                t.TCP_ACCEL: o.acceleration, t.FT_RAW: o.flange_wrench,
                t.PLANT_RECORD: [*(c + p for c, p in zip(self.contact, self.push)),
                                 *o.joint_positions, *o.joint_velocities,
                                 (k - self.command_step(k)) * self.cfg.period]}

    # --- driving ----------------------------------------------------------------------------
    def start(self, now: float) -> None:
        """Publish state 0 and start the clock (lockstep: fill the pipeline)."""
        self.started = True
        self._t0 = self._start_wall = self._last_progress = self._last_command = now
        self._snapshot()
        self._publish(now)
        if self.cfg.timing == 'lockstep':
            self._fill(now)

    def on_command(self, stamp_ns: int, cmd: np.ndarray, now: float) -> None:
        """A valid command (COM twist, world) stamped ``stamp_ns``."""
        if not self.started or self.finished:
            return
        j = self.step_of(stamp_ns)
        if j is None:
            self._count('rejected_stamp')
            return
        if self.stop_cause is not None and not self.stop_latched:
            if j >= self._stop_step:        # the loop is alive again
                self._resume(now)
            return
        self._last_command = now
        sent = self._sent_at.pop(j, None)
        if sent is not None:
            self.latencies.append(now - sent)
        if self.cfg.timing == 'realtime':
            if self._newest is not None and j <= self._newest[0]:
                self._count('stale_commands')
            else:
                self._newest = (j, cmd)
            return
        if j < self.c:
            self._count('stale_commands')
            return
        if j > self.k:
            self._count('rejected_future')
            return
        if j > self.c:                      # one before it went missing: keep it
            self._future[j] = cmd
            return
        self._apply(j, cmd, j, now)
        while self.c in self._future:
            self._apply(self.c, self._future.pop(self.c), self.c, now)
        self._fill(now)

    def on_tick(self, now: float) -> None:
        """Clock tick: lockstep watchdog and re-sends; realtime steps; stop stepping."""
        if not self.started or self.finished:
            return
        if self.cfg.timing == 'realtime':
            self.ticks.append(now)
        if self._stale(now):
            self._step_stopped(now)
            return
        if self.cfg.timing == 'realtime':
            self._step_realtime(now)
            return
        if now - self._last_progress < self.cfg.lockstep_timeout:
            return
        if self._retries < self.cfg.lockstep_max_retries:
            self._retries += 1
            self._count('lockstep_retries')
            self.sink.log('warning', f'no command for step {self.c}; re-sending it')
            self.sink.resend(self.c)
            self._last_progress = now
        else:
            self._count('lockstep_misses')
            self.sink.log('warning', f'step {self.c} advanced with the held command')
            self._apply(self.c, self.held, None, now)
            while self.c in self._future:
                self._apply(self.c, self._future.pop(self.c), self.c, now)
            self._fill(now)

    # --- internals --------------------------------------------------------------------------
    def _count(self, key: str, n: int = 1) -> None:
        self.counters[key] = self.counters.get(key, 0) + n

    def _snapshot(self) -> None:
        """What applying the command of the current state needs of it later (and what the
        node publishes of it: computed once)."""
        o = self.out = self.plant.outputs()
        self.contact = o.contact_wrench
        self._snapshots[self.k] = (_rotate(o.rotation, self._com), self.contact)

    # The command's path to the plant (a plant of several robots overrides these four).
    def _violation(self, cmd: np.ndarray, dt: float, snapshot) -> str | None:
        return self.limits.violation(cmd, self.held, dt, snapshot[1])

    def _ramp(self) -> np.ndarray:
        return self.limits.ramp_to_rest(self.held, self.cfg.period)

    def _command(self, cmd: np.ndarray, snapshot) -> None:
        """The COM twist command to the controller, moved to the sensor frame."""
        self.plant.command(com_to_sensor(cmd, snapshot[0]))

    def _publish(self, now: float) -> None:
        self._sent_at.setdefault(self.k, now)
        if len(self._sent_at) > 1000:               # states whose command never came
            for old in sorted(self._sent_at)[:-100]:
                del self._sent_at[old]
        self.sink.publish_state(self.k)
        self._last_progress = now

    def _advance(self, now: float) -> None:
        """Physics k → k+1 on the oldest pending command."""
        T = self.cfg.period
        self.sink.before_advance(self.k)
        push = self.pushes.mean_over(self.k * T, T)
        if push != self.push:
            self.plant.set_external_wrench(push)
        self.push = push
        self.plant.advance()
        self.k += 1
        self._snapshot()
        self._publish(now)
        self._note_finish(now)

    def _note_finish(self, now: float) -> None:
        if self._finish_wall is None and self.finished:
            self._finish_wall = now

    def _fill(self, now: float) -> None:
        """Lockstep: advance as far as the applied commands and the depth allow."""
        n = self.cfg.total_steps
        while self.k < self.c + self.depth and (n is None or self.k < n):
            self._advance(now)

    def _apply(self, j: int, cmd: np.ndarray, cmd_step: int | None, now: float) -> None:
        """The command of period j (COM twist, world) to the controller. ``cmd_step``: the
        step it was computed for (None: held); the commanded acceleration is taken over
        the commands' own time step (realtime may skip some)."""
        T = self.cfg.period
        dt = T
        prev = self._held_stamp
        if cmd_step is not None and prev is not None and cmd_step > prev:
            dt = max(T, (cmd_step - prev) * T)
        if cmd_step is not None:
            self._held_stamp = cmd_step
        snapshot = self._snapshots.pop(j)
        if self.stop_cause is None:
            cause = self._violation(cmd, dt, snapshot)
            if cause is not None:
                self._protective_stop(j, f'safety limit: {cause}', latched=True, now=now)
        if self.stop_cause is not None:
            cmd = self._ramp()
        self._command(cmd, snapshot)
        self.held = list(cmd)
        self.c = j + 1
        self._retries = 0
        self._last_progress = now
        self.counters['steps'] = self.c
        self._note_finish(now)
        self.sink.step_done(self.c)

    def _step_realtime(self, now: float) -> None:
        T, bound = self.cfg.period, self.cfg.realtime_max_catchup
        due = int(math.floor((now - self._t0) / T + 1e-9))     # the state that is due
        n = due - self.k
        if n > bound:
            self.timing['overruns'] += 1
            self.timing['skipped_steps'] += n - bound
            self._t0 += (n - bound) * T
            n = bound
        for _ in range(max(n, 0)):
            if self.finished:
                return
            if now - (self._t0 + (self.k + 1) * T) > T:
                self.timing['late_steps'] += 1
            j, cmd = (None, self.held) if self._newest is None else self._newest
            if j != self.k:
                self._count('held_commands')
            if j is not None:
                self.command_steps[self.k + 1] = j
                if len(self.command_steps) > 1000:
                    self.command_steps.pop(min(self.command_steps))
            self._apply(self.k, cmd, j if j != self._held_stamp else None, now)
            self._advance(now)

    def _stale(self, now: float) -> bool:
        """No valid command for watchdog_timeout: start the protective stop."""
        if self.stop_cause is None and self.c > 0 and \
                now - self._last_command > self.cfg.watchdog_timeout:
            self._protective_stop(self.c, 'stale command: no valid command for '
                                  f'{self.cfg.watchdog_timeout:g} s', latched=False, now=now)
            return True
        return self.stop_cause is not None and not self.stop_latched

    def _protective_stop(self, j: int, cause: str, latched: bool, now: float) -> None:
        self.stop_cause, self.stop_latched, self._stop_step = cause, latched, j
        self._count('protective_stops')
        self.sink.log('error', f'protective stop at step {j}: {cause}')
        self.sink.status_changed(j)
        if not latched:      # the loop is dead: step on, at the run's pace
            pace = (now - self._start_wall) / max(self.k, 1)
            self._stop_pace = self.cfg.period if self.cfg.timing == 'realtime' else \
                max(self.cfg.period, pace)
            self._stop_t0, self._stop_steps = now, 0

    def _step_stopped(self, now: float) -> None:
        """Protective stop (not latched): ramp to rest on the stop's own clock."""
        due = int((now - self._stop_t0) / self._stop_pace)
        n = min(due - self._stop_steps, self.cfg.realtime_max_catchup)
        self._stop_steps = max(self._stop_steps, due - n) + max(n, 0)
        for _ in range(max(n, 0)):
            if self.finished:
                return
            while self.c <= self.k and not self.finished:   # commands still owed
                self._apply(self.c, self.held, None, now)
            if self.k >= (self.cfg.total_steps or math.inf):
                return
            self._advance(now)

    def _resume(self, now: float) -> None:
        self.sink.log('warning', f'commands are back at step {self.k}: resuming')
        self.stop_cause = None
        self._count('resumes')
        self._last_command = self._last_progress = now
        self._newest = None
        self.sink.status_changed(self.k)
        if self.cfg.timing == 'lockstep':
            if self.c <= self.k:
                self.sink.resend(self.c)
            self._fill(now)
        else:
            self._t0 = now - self.k * self.cfg.period

    def rate_report(self, now: float) -> dict[str, int]:
        """Wall-clock figures: throughput, loop latency, realtime tick jitter (µs)."""
        end = now if self._finish_wall is None else self._finish_wall
        wall = end - self._start_wall if self.started else 0.0
        out = dict(self.timing, wall_time_ms=int(wall * 1000), pipeline_depth=self.depth,
                   steps_per_wall_second=int(self.k / wall) if wall > 0 else 0)
        if self.latencies:
            lat = np.array(self.latencies) * 1e6
            out.update(loop_latency_p50_us=int(np.percentile(lat, 50)),
                       loop_latency_p99_us=int(np.percentile(lat, 99)),
                       loop_latency_max_us=int(lat.max()))
        if len(self.ticks) > 2:
            err = np.abs(np.diff(self.ticks) - self.cfg.period) * 1e6
            out.update(period_jitter_p50_us=int(np.percentile(err, 50)),
                       period_jitter_p99_us=int(np.percentile(err, 99)),
                       period_jitter_max_us=int(err.max()))
        return out
