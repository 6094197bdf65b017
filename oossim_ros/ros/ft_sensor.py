"""ft_sensor: raw flange wrench -> the sensor's measurement chain (bias, low-pass,
range/saturation, quantisation, output rate; ~/tare removes the bias) -> contact wrench
on the mock-up (payload weight and inertia removed, seeded noise added)."""

import numpy as np
from std_srvs.srv import Trigger

from oossim_ros.blocks import rotation

from oossim_ros.wire import topics
from oossim_ros.blocks.ft_sensor.compensation import FtCompensation
from oossim_ros.blocks.ft_sensor.sensor_model import FtSensorModel
from oossim_ros.config.blocks import FtSensorConfig
from oossim_ros.ros import messages
from oossim_ros.ros.runtime import run
from oossim_ros.ros.step_node import StepNode


class FtSensorNode(StepNode):
    def __init__(self):
        super().__init__('ft_sensor')
        p = self.p
        self.model = FtCompensation(p['payload_mass'], p['payload_com'],
                                    np.reshape(p['payload_inertia'], (3, 3)), p['gravity'],
                                    p['compensate_inertia'],
                                    p['noise_force_std'], p['noise_torque_std'], p['seed'])
        self.sensor = FtSensorModel(FtSensorConfig.from_node(p))
        self.wire()
        self.create_service(Trigger, '~/tare', self._on_tare)

    def _on_tare(self, _request, response):
        """Average the next tare_samples readings minus the payload's own load in each
        sample (weight and inertial load): only the bias (and any contact) goes."""
        self.sensor.start_tare(self.p['tare_samples'])
        response.success = True
        response.message = f"averaging the next {self.p['tare_samples']} samples"
        self.get_logger().info('tare: ' + response.message)
        return response

    def apply_live(self, changes, step):
        p = self.p
        self.model.noise_std = np.array([p['noise_force_std']] * 3 + [p['noise_torque_std']] * 3)
        self.sensor.bias = np.asarray(p['bias'], float)
        return {}

    def compute(self, stamp, values):
        R = rotation.to_matrix(rotation.normalize(values[topics.TCP_POSE.name]))
        twist, accel = values[topics.TCP_TWIST.name], values[topics.TCP_ACCEL.name]
        measured = self.sensor.measure(values[topics.FT_RAW.name],
                                       self.model.payload_load(R, twist, accel))
        if self.sensor.saturated:
            self.count('saturated_samples')
        st = self.sensor.tare_status
        self.counters['tare_done'] = int(st.state == 'done')
        wrench = self.model.contact_wrench(measured, R, twist, accel)
        return [(self.pubs[topics.FT_WRENCH], messages.wrench_msg(wrench, stamp, topics.FRAME_WORLD))]


def main():
    run(FtSensorNode)
