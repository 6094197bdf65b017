"""delay_channel: v1(k) -> v1(k-µ), µ = round(delay/T) samples."""

from geometry_msgs.msg import TwistStamped

from .. import topics
from ..delay_line import DelayLine, delay_samples
from . import messages
from .runtime import run
from .step_node import StepNode


class DelayChannelNode(StepNode):
    def __init__(self):
        super().__init__('delay_channel')
        p = self.p
        self.line = DelayLine(delay_samples(p['delay_ms'] * 1e-3, p['control_period']),
                              p['initial_fill'])
        self.counters['delay_samples'] = self.line.samples
        self.pub = self.output(topics.DELAY_TWIST, TwistStamped)
        self.add_input(topics.SAT_TWIST, TwistStamped, topics.FRAME_WORLD, messages.twist_vec)

    def compute(self, stamp, values):
        out = self.line.push(values[topics.SAT_TWIST.name])
        return [(self.pub, messages.twist_msg(out, stamp, topics.FRAME_WORLD))]


def main():
    run(DelayChannelNode)
