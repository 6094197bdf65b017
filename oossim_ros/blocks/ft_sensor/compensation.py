"""FT sensor emulation: payload compensation (weight and inertia) and noise. Pure.

From the sensor's wrench (f_s, τ_s: the mock-up's on the flange, sensor frame, torque
about S) and the mock-up's known mass m, COM offset r = C − S and inertia I (R: sensor ->
world, r_w = R·r, I_w the inertia in world axes), the contact wrench (τ_c about C):
    f_c = R·f_s − m·g + m·a_C
    τ_c = R·(τ_s − r × f_s) + I_w·α + ω × I_w·ω,   a_C = a_S + α × r_w + ω × (ω × r_w)
with the sensor frame's twist and acceleration measured at the instant of the wrench.
Derivation: docs/physics.md#payload-compensation
"""

from __future__ import annotations

import numpy as np

from oossim_ros.blocks import rotation


class FtCompensation:
    def __init__(self, payload_mass: float, payload_com, payload_inertia, gravity,
                 inertial: bool = True, noise_force_std: float = 0.0,
                 noise_torque_std: float = 0.0, seed: int = 0):
        self.mass = float(payload_mass)
        self.com = np.asarray(payload_com, float)
        self.inertia = np.asarray(payload_inertia, float).reshape(3, 3)
        self.gravity = np.asarray(gravity, float)
        self.inertial = inertial
        self.noise_std = np.array([noise_force_std] * 3 + [noise_torque_std] * 3)
        self._rng = np.random.default_rng(seed)

    def payload_load(self, sensor_rotation: np.ndarray, sensor_twist: np.ndarray | None = None,
                     sensor_accel: np.ndarray | None = None) -> np.ndarray:
        """The raw wrench (sensor frame) the payload alone exerts in this motion: what
        ``contact_wrench`` maps to zero contact (noise aside)."""
        R = sensor_rotation
        f_w = self.mass * self.gravity
        tau_w = np.zeros(3)
        if self.inertial and sensor_twist is not None and sensor_accel is not None:
            w, a_s, alpha = sensor_twist[3:], sensor_accel[:3], sensor_accel[3:]
            r_w = R @ self.com
            a_c = a_s + rotation.cross(alpha, r_w) + rotation.cross(w, rotation.cross(w, r_w))
            inertia_w = R @ self.inertia @ R.T
            f_w = f_w - self.mass * a_c
            tau_w = -(inertia_w @ alpha + rotation.cross(w, inertia_w @ w))
        f_s = R.T @ f_w
        return np.concatenate((f_s, rotation.cross(self.com, f_s) + R.T @ tau_w))

    def contact_wrench(self, raw_sensor: np.ndarray, sensor_rotation: np.ndarray,
                       sensor_twist: np.ndarray | None = None,
                       sensor_accel: np.ndarray | None = None) -> np.ndarray:
        """Contact wrench on the mock-up (world axes, torque about its COM), plus noise.

        ``sensor_twist`` [v_S; ω] and ``sensor_accel`` [a_S; α]: the sensor frame's
        motion in world axes (both needed for the inertial compensation).
        """
        R = sensor_rotation
        f_s, tau_s = raw_sensor[:3], raw_sensor[3:]
        f_c = R @ f_s - self.mass * self.gravity
        tau_c = R @ (tau_s - rotation.cross(self.com, f_s))
        if self.inertial and sensor_twist is not None and sensor_accel is not None:
            w, a_s, alpha = sensor_twist[3:], sensor_accel[:3], sensor_accel[3:]
            r_w = R @ self.com
            a_c = a_s + rotation.cross(alpha, r_w) + rotation.cross(w, rotation.cross(w, r_w))
            inertia_w = R @ self.inertia @ R.T
            f_c = f_c + self.mass * a_c
            tau_c = tau_c + inertia_w @ alpha + rotation.cross(w, inertia_w @ w)
        return np.concatenate((f_c, tau_c)) + self.noise_std * self._rng.standard_normal(6)
