"""satellite_dynamics: contact wrench -> twist v1 of the free-floating satellite (admittance)."""

from oossim_ros.blocks.satellite.step import SatelliteStep
from oossim_ros.ros.runtime import run
from oossim_ros.ros.step_node import StepNode


class SatelliteDynamicsNode(StepNode):
    def __init__(self, argv=None, intra=None, namespace=None):
        super().__init__('satellite_dynamics', SatelliteStep, argv, intra, namespace)


def main():
    run(SatelliteDynamicsNode)
