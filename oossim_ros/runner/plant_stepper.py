"""The robot plant's stepping: commands applied in order, the physics advanced, the states
published; watchdog and protective stop. Pure (no ROS): the node feeds it commands and
clock ticks and publishes what it is told to through a ``StepperSink``.

Step k: the plant's state k is published; the command stamped k (computed by the loop
from state k) is the controller's input for the period k → k+1. When that happens is the
clock's (``clocks``: lockstep, realtime with its playout point); what a command needs of
the plant is its command path (``blocks.robot.command_path``).

Protective stop: no valid command for ``watchdog_timeout`` (not latched: resumes when
commands come back; the plant steps on its own meanwhile, ``clocks.StopClock``) or a
safety limit crossed (latched): the command becomes a ramp to rest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np

from oossim_ros.blocks.robot.command_path import CommandPath
from oossim_ros.blocks.robot.pushes import PushSchedule
from oossim_ros.runner.clocks import LockstepClock, RealtimeClock, StopClock
from oossim_ros.runner.history import BoundedMap, Window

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
    playout_periods: int = 0         # realtime: A, the command of step j − A is applied at j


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
    def __init__(self, plant, path: CommandPath, pushes: PushSchedule, config: StepperConfig,
                 sink: StepperSink, initial_command: Sequence[float] | None = None):
        c = config
        if c.timing not in TIMINGS:
            raise ValueError(f'timing must be one of {TIMINGS}, got {c.timing!r}')
        if not 0 <= c.pipeline_depth <= plant.latency_periods:
            raise ValueError(f'pipeline_depth={c.pipeline_depth} must be in [0, '
                             f'{plant.latency_periods}] (the plant\'s latency_periods L)')
        self.plant, self.path, self.pushes, self.cfg, self.sink = plant, path, pushes, c, sink
        self.period_ns = int(round(c.period * 1e9))
        self.depth = c.pipeline_depth if c.timing == 'lockstep' else 0
        self.k = 0                   # the plant's state (published)
        self.c = 0                   # commands 0 .. c−1 applied
        self.held = [0.0] * path.size if initial_command is None else \
            np.asarray(initial_command, float).tolist()
        self.held_stamp: int | None = None        # step of the last live command applied
        self.push = [0.0] * 6                     # external wrench of the last period
        self._snapshots: dict[int, object] = {}   # state -> what its command is applied with
        self.command_steps = BoundedMap(1000)     # state -> step of the command that led there
        self.started = False
        self.stop_cause: str | None = None
        self.stop_latched = False
        self._stop_step = 0
        self._start_wall = self.last_progress = self._last_command = 0.0
        self._finish_wall: float | None = None     # when the last step was done
        self._sent_at = BoundedMap(1000)          # state -> wall time first sent
        self.latencies = Window()                 # state k sent -> command k in, s
        self.ticks = Window()                     # realtime tick times
        self.counters = dict(steps=0, lockstep_retries=0, lockstep_misses=0, held_commands=0,
                             protective_stops=0, resumes=0)
        self.timing = dict(late_steps=0, overruns=0, skipped_steps=0)
        self._run_clock = LockstepClock(self) if c.timing == 'lockstep' else \
            RealtimeClock(self, c.playout_periods)
        self.clock = self._run_clock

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
        order: the loop's inputs first, then the record (ground truth)."""
        return self.path.outputs((k - self.command_step(k)) * self.cfg.period, self.push)

    # --- driving ----------------------------------------------------------------------------
    def start(self, now: float) -> None:
        """Publish state 0 and start the clock (lockstep: fill the pipeline)."""
        self.started = True
        self._start_wall = self.last_progress = self._last_command = now
        self._snapshots[self.k] = self.path.snapshot()
        self._publish(now)
        self.clock.start(now)

    def on_command(self, stamp_ns: int, cmd: Sequence[float], now: float) -> None:
        """A valid command stamped ``stamp_ns``."""
        if not self.started or self.finished:
            return
        j = self.step_of(stamp_ns)
        if j is None:
            self.count('rejected_stamp')
            return
        if self.stop_cause is not None and not self.stop_latched:
            if j >= self._stop_step:        # the loop is alive again
                self._resume(now)
            return
        self._last_command = now
        sent = self._sent_at.pop(j, None)
        if sent is not None:
            self.latencies.append(now - sent)
        self.clock.on_command(j, cmd, now)

    def on_tick(self, now: float) -> None:
        """Clock tick: the clock's due work; the watchdog."""
        if not self.started or self.finished:
            return
        if self.cfg.timing == 'realtime':
            self.ticks.append(now)
        self._watch(now)
        self.clock.on_tick(now)

    # --- what the clocks do -----------------------------------------------------------------
    def count(self, key: str, n: int = 1) -> None:
        self.counters[key] = self.counters.get(key, 0) + n

    def apply(self, j: int, cmd: Sequence[float], cmd_step: int | None, now: float) -> None:
        """The command of period j to the controller. ``cmd_step``: the step it was
        computed for (None: held); the commanded acceleration is taken over the commands'
        own time step (realtime may skip some)."""
        T = self.cfg.period
        dt = T
        prev = self.held_stamp
        if cmd_step is not None and prev is not None and cmd_step > prev:
            dt = max(T, (cmd_step - prev) * T)
        if cmd_step is not None:
            self.held_stamp = cmd_step
        snapshot = self._snapshots.pop(j)
        if self.stop_cause is None:
            cause = self.path.violation(cmd, self.held, dt, snapshot)
            if cause is not None:
                self._protective_stop(j, f'safety limit: {cause}', latched=True, now=now)
        if self.stop_cause is not None:
            cmd = self.path.ramp(self.held, T)
        self.path.deliver(cmd, snapshot)
        self.held = list(cmd)
        self.c = j + 1
        self.last_progress = now
        self.counters['steps'] = self.c
        self._note_finish(now)
        self.sink.step_done(self.c)

    def advance(self, now: float) -> None:
        """Physics k → k+1 on the oldest pending command; state k+1 published."""
        T = self.cfg.period
        self.sink.before_advance(self.k)
        push = self.pushes.mean_over(self.k * T, T)
        if push != self.push:
            self.plant.set_external_wrench(push)
        self.push = push
        self.plant.advance()
        self.k += 1
        self._snapshots[self.k] = self.path.snapshot()
        self._publish(now)
        self._note_finish(now)

    # --- internals --------------------------------------------------------------------------
    def _publish(self, now: float) -> None:
        self._sent_at.setdefault(self.k, now)
        self.sink.publish_state(self.k)
        self.last_progress = now

    def _note_finish(self, now: float) -> None:
        if self._finish_wall is None and self.finished:
            self._finish_wall = now

    def _watch(self, now: float) -> None:
        """No valid command for watchdog_timeout: the protective stop (not latched)."""
        if self.stop_cause is None and self.c > 0 and \
                now - self._last_command > self.cfg.watchdog_timeout:
            self._protective_stop(self.c, 'stale command: no valid command for '
                                  f'{self.cfg.watchdog_timeout:g} s', latched=False, now=now)

    def _protective_stop(self, j: int, cause: str, latched: bool, now: float) -> None:
        self.stop_cause, self.stop_latched, self._stop_step = cause, latched, j
        self.count('protective_stops')
        self.sink.log('error', f'protective stop at step {j}: {cause}')
        self.sink.status_changed(j)
        if not latched:      # the loop is dead: step on, at the run's pace
            pace = (now - self._start_wall) / max(self.k, 1)
            T = self.cfg.period
            self.clock = StopClock(self, now, T if self.cfg.timing == 'realtime' else
                                   max(T, pace))

    def _resume(self, now: float) -> None:
        self.sink.log('warning', f'commands are back at step {self.k}: resuming')
        self.stop_cause = None
        self.count('resumes')
        self._last_command = self.last_progress = now
        self.sink.status_changed(self.k)
        self.clock = self._run_clock
        self.clock.resume(now)

    def rate_report(self, now: float) -> dict[str, int]:
        """Wall-clock figures: throughput, loop latency, realtime tick jitter (µs; the
        last ``history.Window`` values)."""
        end = now if self._finish_wall is None else self._finish_wall
        wall = end - self._start_wall if self.started else 0.0
        out = dict(self.timing, wall_time_ms=int(wall * 1000), pipeline_depth=self.depth,
                   steps_per_wall_second=int(self.k / wall) if wall > 0 else 0)
        if len(self.latencies):
            lat = self.latencies.array() * 1e6
            out.update(loop_latency_p50_us=int(np.percentile(lat, 50)),
                       loop_latency_p99_us=int(np.percentile(lat, 99)),
                       loop_latency_max_us=int(lat.max()))
        if len(self.ticks) > 2:
            err = np.abs(np.diff(self.ticks.array()) - self.cfg.period) * 1e6
            out.update(period_jitter_p50_us=int(np.percentile(err, 50)),
                       period_jitter_p99_us=int(np.percentile(err, 99)),
                       period_jitter_max_us=int(err.max()))
        return out


def robot_stepper(p: dict, sink: StepperSink) -> PlantStepper:
    """robot_plant's stepper from the node's parameters: the plant (``blocks.robot.step``)
    stepped as ``timing``, ``pipeline_depth`` and ``playout_periods`` say."""
    from oossim_ros.blocks.robot.step import plant_block

    b = plant_block(p)
    total = int(round(p['duration'] / p['control_period'])) or None
    config = StepperConfig(p['control_period'], total, p['timing'], b.depth,
                           p['lockstep_timeout'], p['lockstep_max_retries'],
                           p['watchdog_timeout'], p['realtime_max_catchup'],
                           p['playout_periods'])
    return PlantStepper(b.plant, b.path, b.pushes, config, sink, b.initial_command)
