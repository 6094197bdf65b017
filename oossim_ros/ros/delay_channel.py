"""delay_channel: the loop's latency. Command path v1(k) -> v1(k−µ(k)) with optional drift,
jitter and loss (hold-last); optionally the measurement path ft_sensor/wrench ->
delay/wrench likewise.

realtime: the graph's own transport adds to µ (a command reaches the robot some steps
after its step). The plant reports each step's command age (robot/record); the channel
takes the median lag of the last ``LAG_WINDOW`` steps off µ, so the loop's effective
delay is the configured one whenever that is larger."""

from oossim_ros.blocks.delay.delay_line import path_model
from oossim_ros.blocks.delay.step import DelayStep
from oossim_ros.ros.runtime import run
from oossim_ros.ros.step_node import StepNode
from oossim_ros.wire import topics

_AGE = topics.LAYOUTS[topics.PLANT_RECORD.type].index('command_age')


class DelayChannelNode(StepNode):
    def __init__(self, argv=None, intra=None, namespace=None):
        super().__init__('delay_channel', DelayStep, argv, intra, namespace)

    def on_side_input(self, topic, values) -> None:
        if topic == topics.PLANT_RECORD:      # realtime: the command age the plant applied
            self.logic.note_command_age(values[_AGE])

    def check_live(self, values, name):
        path_model(values, '', 0)               # ValueError naming what is wrong

    def apply_live(self, changes, step):
        self.logic.apply_live()
        return {}


def main():
    run(DelayChannelNode)
