"""tdpa: passivity observer and controller on the delay two-port -> command v2.

Also observes the whole channel (delay + controller + robot) with the mock-up's measured
COM twist; ``observer: channel`` lets the controller remove that deficit too."""

from oossim_ros.blocks.passivity.step import TdpaStep
from oossim_ros.ros.runtime import run
from oossim_ros.ros.step_node import StepNode


class TdpaNode(StepNode):
    def __init__(self, argv=None, intra=None, namespace=None):
        super().__init__('tdpa', TdpaStep, argv, intra, namespace)

    def apply_live(self, changes, step):
        return {'written_off_J': self.logic.set_mode(changes['pc_mode'])}


def main():
    run(TdpaNode)
