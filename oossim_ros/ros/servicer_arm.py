"""servicer_arm: the servicer's arm command in the capture: the client's measured pose and
the arm's state -> the arm's joint targets and phase (``blocks.servicer.arm_step``)."""

from oossim_ros.blocks.servicer.arm_step import ServicerArmStep
from oossim_ros.ros.runtime import run
from oossim_ros.ros.step_node import StepNode


class ServicerArmNode(StepNode):
    def __init__(self, argv=None, intra=None, namespace=None):
        super().__init__('servicer_arm', ServicerArmStep, argv, intra, namespace)


def main():
    run(ServicerArmNode)
