"""ft_sensor's step: the raw flange wrench and the sensor frame's motion -> the contact
wrench on the mock-up (sensor chain, then payload weight and inertia removed)."""

from __future__ import annotations

import numpy as np

from oossim_ros.blocks import vec3
from oossim_ros.blocks.ft_sensor.compensation import FtCompensation
from oossim_ros.blocks.ft_sensor.sensor_model import FtSensorModel
from oossim_ros.config.blocks import FtCompensationConfig, FtSensorConfig
from oossim_ros.wire import topics as t


class FtSensorStep:
    def __init__(self, p: dict):
        self.p = p
        self.model = FtCompensation(FtCompensationConfig.from_node(p))
        self.sensor = FtSensorModel(FtSensorConfig.from_node(p))
        self.arm = None
        if p['arm_payload']:
            from oossim_ros.blocks.ft_sensor.arm_payload import ArmPayload
            from oossim_ros.blocks.servicer.hall import SENSOR_TO_BASE
            self.arm = ArmPayload(sensor_to_base=SENSOR_TO_BASE)

    def counters(self) -> dict[str, int]:
        s = self.sensor
        return {'saturated_samples': s.saturated_samples,
                'tare_done': int(s.tare_status.state == 'done')}

    def apply_live(self) -> None:
        p = self.p
        self.model.set_noise(p['noise_force_std'], p['noise_torque_std'])
        self.sensor.bias = np.asarray(p['bias'], float)

    def step(self, k: int, v: dict) -> dict:
        R = vec3.quat_matrix(vec3.unit_quat(v[t.TCP_POSE.name]))
        twist, accel = v[t.TCP_TWIST.name], v[t.TCP_ACCEL.name]
        measured = self.sensor.measure_list(
            v[t.FT_RAW.name], lambda: self.model.payload_load(R, twist, accel))
        if self.arm is not None:                 # F_s − F_g(q): the arm's weight out
            state = v[t.ARM_STATE.name]
            q = np.concatenate((state[:7], state[14:16]))
            g = self.arm.gravity_wrench(q, np.reshape(R, (3, 3)), self.model.gravity).tolist()
            measured = [a - b for a, b in zip(measured, g)]
        return {t.FT_WRENCH: self.model.contact_wrench(measured, R, twist, accel)}
