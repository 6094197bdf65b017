"""delay_channel: the loop's latency. Command path v1(k) -> v1(k−µ(k)) with optional drift,
jitter and loss (hold-last); optionally the measurement path ft_sensor/wrench ->
delay/wrench likewise.

realtime: the graph's own transport adds to µ (a command reaches the robot some steps
after its step). The plant reports each step's command age (robot/record); the channel
takes the median lag of the last ``LAG_WINDOW`` steps off µ, so the loop's effective
delay is the configured one whenever that is larger."""

import statistics
from collections import deque

from oossim_ros.wire import cdr, topics
from oossim_ros.blocks.delay.delay_line import path_model
from oossim_ros.ros import messages
from oossim_ros.ros.runtime import run
from oossim_ros.ros.step_node import StepNode

LAG_WINDOW = 50        # plant steps the transport lag estimate is the median of
_AGE = len(topics.LAYOUTS[topics.PLANT_RECORD.type]) - 1   # command_age: the last field


class DelayChannelNode(StepNode):
    def __init__(self):
        super().__init__('delay_channel')
        p = self.p
        self.command = path_model(p, '', p['seed'])
        self.measurement = path_model(p, 'measurement_', p['seed'] + 1) \
            if p['measurement_path'] else None
        self.realtime = p['timing'] == 'realtime'
        self._ages: deque[int] = deque(maxlen=LAG_WINDOW)
        self.lag = 0                       # samples of transport lag taken off µ
        self.wire(side={topics.PLANT_RECORD: self._on_plant})

    def _on_plant(self, data: bytes) -> None:
        """The age of the command the plant applied, in steps: 1 is on time (the command
        of the step before), each step more is transport lag."""
        try:
            age = messages.read_fields(data, _AGE + 1)[_AGE]
        except cdr.CdrError:
            return
        if 0 <= age < 10.0:
            self._ages.append(int(round(age / self.p['control_period'])))
            self.lag = max(0, int(statistics.median_low(self._ages)) - 1)

    def check_live(self, values, name):
        path_model(values, '', 0)               # ValueError naming what is wrong

    def apply_live(self, changes, step):
        p, T = self.p, self.p['control_period']
        samples = lambda ms: int(round(ms * 1e-3 / T))  # noqa: E731
        self.command.retune(samples(p['delay_ms']), samples(p['variation_ms']),
                            samples(p['jitter_ms']), p['loss_probability'],
                            p['loss_burst_length'])
        return {}

    def _step(self, stamp: int) -> int | None:
        return stamp // self.period_ns if self.realtime else None

    def compute_measurement(self, stamp, values):
        out = self.measurement.push(values[topics.FT_WRENCH.name], self._step(stamp))
        return [(self.pubs[topics.DELAY_WRENCH], messages.wrench_msg(out, stamp, topics.FRAME_WORLD))]

    def compute(self, stamp, values):
        out = self.command.push(values[topics.SAT_TWIST.name], self._step(stamp), self.lag)
        T = self.p['control_period']
        c, m = self.command, self.measurement
        self.counters.update(command_lost=c.lost, command_held=c.held,
                             command_reordered=c.reordered)
        if m is not None:
            self.counters.update(measurement_lost=m.lost, measurement_held=m.held,
                                 measurement_reordered=m.reordered)
        return [(self.pubs[topics.DELAY_TWIST], messages.twist_msg(out, stamp, topics.FRAME_WORLD)),
                (self.pubs[topics.DELAY_RECORD], cdr.encode_stamped(stamp, topics.FRAME_WORLD, [
                    c.last_mu * T, c.last_delay * T,
                    (m.last_delay * T) if m is not None else 0.0, self.lag * T]))]


def main():
    run(DelayChannelNode)
