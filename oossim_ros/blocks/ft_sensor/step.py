"""ft_sensor's step: the raw flange wrench and the sensor frame's motion -> the contact
wrench on the mock-up (sensor chain, then payload weight and inertia removed)."""

from __future__ import annotations

import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.ft_sensor.compensation import FtCompensation
from oossim_ros.blocks.ft_sensor.sensor_model import FtSensorModel
from oossim_ros.config.blocks import FtSensorConfig
from oossim_ros.wire import topics as t


class FtSensorStep:
    def __init__(self, p: dict, counters: dict):
        self.p, self.counters = p, counters
        self.model = FtCompensation(p['payload_mass'], p['payload_com'],
                                    np.reshape(p['payload_inertia'], (3, 3)), p['gravity'],
                                    p['compensate_inertia'],
                                    p['noise_force_std'], p['noise_torque_std'], p['seed'])
        self.sensor = FtSensorModel(FtSensorConfig.from_node(p))
        self.arm = None
        if p['arm_payload']:
            from oossim_ros.blocks.ft_sensor.arm_payload import ArmPayload
            from oossim_ros.blocks.servicer.hall import SENSOR_TO_BASE
            self.arm = ArmPayload(sensor_to_base=SENSOR_TO_BASE)

    def apply_live(self) -> None:
        p = self.p
        self.model.noise_std = np.array([p['noise_force_std']] * 3 + [p['noise_torque_std']] * 3)
        self.sensor.bias = np.asarray(p['bias'], float)

    def step(self, k: int, v: dict) -> dict:
        R = rotation.to_matrix(rotation.normalize(v[t.TCP_POSE.name]))
        twist, accel = v[t.TCP_TWIST.name], v[t.TCP_ACCEL.name]
        measured = self.sensor.measure(v[t.FT_RAW.name], self.model.payload_load(R, twist, accel))
        if self.arm is not None:                 # F_s − F_g(q): the arm's weight out
            state = v[t.ARM_STATE.name]
            q = np.concatenate((state[:7], state[14:16]))
            measured = measured - self.arm.gravity_wrench(q, R, self.model.gravity)
        if self.sensor.saturated:
            self.counters['saturated_samples'] = self.counters.get('saturated_samples', 0) + 1
        self.counters['tare_done'] = int(self.sensor.tare_status.state == 'done')
        return {t.FT_WRENCH: self.model.contact_wrench(measured, R, twist, accel)}
