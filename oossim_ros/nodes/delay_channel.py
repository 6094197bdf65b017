"""delay_channel: the loop's latency. Command path v1(k) -> v1(k−µ(k)) with optional drift,
jitter and loss (hold-last); optionally the measurement path ft_sensor/wrench ->
delay/wrench likewise."""

from geometry_msgs.msg import TwistStamped, WrenchStamped
from oossim_interfaces.msg import DelayRecord

from .. import cdr, topics
from ..delay_line import path_model
from . import messages
from .runtime import run
from .step_node import StepNode


class DelayChannelNode(StepNode):
    def __init__(self):
        super().__init__('delay_channel')
        p = self.p
        self.command = path_model(p, '', p['seed'])
        self.measurement = path_model(p, 'measurement_', p['seed'] + 1) \
            if p['measurement_path'] else None
        self.pub = self.output(topics.DELAY_TWIST, TwistStamped)
        self.record_pub = self.output(topics.DELAY_RECORD, DelayRecord)
        self.add_input(topics.SAT_TWIST, TwistStamped, topics.FRAME_WORLD)
        if self.measurement is not None:
            # runs a half step ahead of the command path: the satellite needs the
            # wrench of step k before it can publish its twist of step k
            self.wrench_pub = self.output(topics.DELAY_WRENCH, WrenchStamped)
            self.add_input(topics.FT_WRENCH, WrenchStamped, topics.FRAME_WORLD,
                           group='measurement',
                           compute=self.compute_measurement)

    def compute_measurement(self, stamp, values):
        out = self.measurement.push(values[topics.FT_WRENCH.name])
        return [(self.wrench_pub, messages.wrench_msg(out, stamp, topics.FRAME_WORLD))]

    def compute(self, stamp, values):
        out = self.command.push(values[topics.SAT_TWIST.name])
        T = self.p['control_period']
        c, m = self.command, self.measurement
        self.counters.update(command_lost=c.lost, command_held=c.held,
                             command_reordered=c.reordered)
        if m is not None:
            self.counters.update(measurement_lost=m.lost, measurement_held=m.held,
                                 measurement_reordered=m.reordered)
        return [(self.pub, messages.twist_msg(out, stamp, topics.FRAME_WORLD)),
                (self.record_pub, cdr.encode_stamped(stamp, topics.FRAME_WORLD, [
                    c.last_mu * T, c.last_delay * T,
                    (m.last_delay * T) if m is not None else 0.0, 0.0]))]


def main():
    run(DelayChannelNode)
