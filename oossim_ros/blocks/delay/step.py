"""delay_channel's step: command path v1(k) -> v1(k−µ(k)), optionally the measurement
path ft_sensor/wrench -> delay/wrench. In realtime the plant applies the command of step
j − A at step j (its playout point, ``playout_periods`` A): A is taken off µ, so the loop's
delay is the configured one; the transport lag the plant reports (the median command
age) is recorded."""

from __future__ import annotations

import statistics
from collections import deque

from oossim_ros.blocks.delay.delay_line import path_model
from oossim_ros.wire import topics as t

LAG_WINDOW = 50        # plant steps the transport lag estimate is the median of


class DelayStep:
    def __init__(self, p: dict):
        self.p = p
        self.command = path_model(p, '', p['seed'])
        self.measurement = path_model(p, 'measurement_', p['seed'] + 1) \
            if p['measurement_path'] else None
        self.realtime = p['timing'] == 'realtime'
        self._ages: deque[int] = deque(maxlen=LAG_WINDOW)
        self.lag = 0                       # samples of transport lag measured (recorded)
        self.playout = p['playout_periods'] if self.realtime else 0   # A, taken off µ
        self.period = p['control_period']

    def note_command_age(self, age_s: float) -> None:
        """The age of the command the plant applied: 1 step is on time (the command of
        the step before), each step more is transport lag."""
        if 0 <= age_s < 10.0:
            self._ages.append(int(round(age_s / self.p['control_period'])))
            self.lag = max(0, int(statistics.median_low(self._ages)) - 1)

    def apply_live(self) -> None:
        p, T = self.p, self.p['control_period']
        samples = lambda ms: int(round(ms * 1e-3 / T))  # noqa: E731
        self.command.retune(samples(p['delay_ms']), samples(p['variation_ms']),
                            samples(p['jitter_ms']), p['loss_probability'],
                            p['loss_burst_length'])

    def step_measurement(self, k: int, v: dict) -> dict:
        return {t.DELAY_WRENCH: self.measurement.push(v[t.FT_WRENCH.name],
                                                      k if self.realtime else None)}

    def counters(self) -> dict[str, int]:
        c, m = self.command, self.measurement
        out = dict(command_lost=c.lost, command_held=c.held, command_reordered=c.reordered)
        if m is not None:
            out.update(measurement_lost=m.lost, measurement_held=m.held,
                       measurement_reordered=m.reordered)
        return out

    def step(self, k: int, v: dict) -> dict:
        out = self.command.push(v[t.SAT_TWIST.name], k if self.realtime else None,
                                self.playout)
        T = self.period
        c, m = self.command, self.measurement
        return {t.DELAY_TWIST: out,
                t.DELAY_RECORD: [c.last_mu * T, c.last_delay * T,
                                 (m.last_delay * T) if m is not None else 0.0, self.lag * T]}
