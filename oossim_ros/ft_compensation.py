"""FT sensor emulation: payload compensation and noise. Pure.

The sensor reports the wrench the mock-up exerts on the flange, (f_s, τ_s), in the
sensor frame, torque about the sensor origin. With the known payload (mass m, COM r in
the sensor frame) at rest, the mock-up's balance gives the contact wrench on it:
    f_c = R·f_s − m·g_w                      (g_w: gravity, world, e.g. (0, 0, −9.81))
    τ_c = R·(τ_s − r × f_s)                  (about the COM)
where R is the sensor's attitude (sensor -> world). Output is in world axes.
"""

from __future__ import annotations

import numpy as np


class FtCompensation:
    def __init__(self, payload_mass: float, payload_com, gravity, noise_force_std: float = 0.0,
                 noise_torque_std: float = 0.0, seed: int = 0):
        self.mass = float(payload_mass)
        self.com = np.asarray(payload_com, float)
        self.gravity = np.asarray(gravity, float)
        self.noise_std = np.array([noise_force_std] * 3 + [noise_torque_std] * 3)
        self._rng = np.random.default_rng(seed)

    def contact_wrench(self, raw_sensor: np.ndarray, sensor_rotation: np.ndarray) -> np.ndarray:
        """Contact wrench on the mock-up (world axes, torque about its COM), plus noise."""
        f_s, tau_s = raw_sensor[:3], raw_sensor[3:]
        f_c = sensor_rotation @ f_s - self.mass * self.gravity
        tau_c = sensor_rotation @ (tau_s - np.cross(self.com, f_s))
        return np.concatenate((f_c, tau_c)) + self.noise_std * self._rng.standard_normal(6)
