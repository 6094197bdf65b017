"""ft_sensor: raw flange wrench -> the sensor's measurement chain (bias, low-pass,
range/saturation, quantisation, output rate; ~/tare removes the bias) -> contact wrench
on the mock-up (payload weight and inertia removed, seeded noise added)."""

from std_srvs.srv import Trigger

from oossim_ros.blocks.ft_sensor.step import FtSensorStep
from oossim_ros.ros.runtime import run
from oossim_ros.ros.step_node import StepNode


class FtSensorNode(StepNode):
    def __init__(self, argv=None, intra=None, namespace=None):
        super().__init__('ft_sensor', FtSensorStep, argv, intra, namespace)
        self.create_service(Trigger, '~/tare', self._on_tare)

    def _on_tare(self, _request, response):
        """Average the next tare_samples readings minus the payload's own load in each
        sample (weight and inertial load): only the bias (and any contact) goes."""
        self.logic.sensor.start_tare(self.p['tare_samples'])
        response.success = True
        response.message = f"averaging the next {self.p['tare_samples']} samples"
        self.get_logger().info('tare: ' + response.message)
        return response

    def apply_live(self, changes, step):
        self.logic.apply_live()
        return {}


def main():
    run(FtSensorNode)
