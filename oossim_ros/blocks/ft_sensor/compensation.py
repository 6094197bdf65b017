"""FT sensor emulation: payload compensation (weight and inertia) and noise. Pure.

From the sensor's wrench (f_s, τ_s: the mock-up's on the flange, sensor frame, torque
about S) and the mock-up's known mass m, COM offset r = C − S and inertia I (R: sensor ->
world, r_w = R·r, I_w = R·I·Rᵀ the inertia in world axes), the contact wrench (τ_c about C):
    f_c = R·f_s − m·g + m·a_C
    τ_c = R·(τ_s − r × f_s) + I_w·α + ω × I_w·ω,   a_C = a_S + α × r_w + ω × (ω × r_w)
with the sensor frame's twist and acceleration measured at the instant of the wrench.
Per step on floats (``vec3``); R is 9 floats row-major or a 3×3 array.
Derivation: docs/physics.md#payload-compensation
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from oossim_ros.blocks import vec3
from oossim_ros.config.blocks import FtCompensationConfig


def _rows(r) -> tuple[float, ...]:
    """A rotation as 9 floats row-major (from a 3×3 array or 9 values)."""
    return tuple(np.asarray(r, float).reshape(-1).tolist()) if hasattr(r, 'shape') else tuple(r)


class FtCompensation:
    def __init__(self, config: FtCompensationConfig):
        c = self.config = config
        self.mass = float(c.payload_mass)
        self.com = np.asarray(c.payload_com, float)
        self.inertia = np.asarray(c.payload_inertia, float).reshape(3, 3)
        self.gravity = np.asarray(c.gravity, float)
        self.inertial = c.compensate_inertia
        self._com = tuple(c.payload_com)
        self._inertia = tuple(float(x) for x in c.payload_inertia)
        self._weight = tuple(self.mass * g for g in c.gravity)        # m·g
        self._rng = np.random.default_rng(c.seed)
        self._draws: list[float] = []
        self.set_noise(c.noise_force_std, c.noise_torque_std)

    @classmethod
    def from_params(cls, **values) -> FtCompensation:
        """The compensation of ``FtCompensationConfig.from_values(values)``."""
        return cls(FtCompensationConfig.from_values(values))

    def set_noise(self, force_std: float, torque_std: float) -> None:
        """The noise's standard deviations (N, N·m) from the next sample on."""
        self._std = (float(force_std),) * 3 + (float(torque_std),) * 3

    @property
    def noise_std(self) -> np.ndarray:
        return np.array(self._std)

    def _noise(self) -> list[float]:
        """6 standard normal draws (the generator's stream, drawn in blocks)."""
        d = self._draws
        if len(d) < 6:
            d.extend(self._rng.standard_normal(4092).tolist())
        out = d[:6]
        del d[:6]
        return out

    def _inertial(self, r, twist: Sequence[float], accel: Sequence[float]):
        """(a_C, I_w·α + ω × I_w·ω) of the payload in this motion (world axes)."""
        w, a_s, alpha = twist[3:6], accel[0:3], accel[3:6]
        r_w = vec3.mat_vec(r, self._com)
        wr = vec3.cross(w, r_w)
        ar, wwr = vec3.cross(alpha, r_w), vec3.cross(w, wr)
        a_c = (a_s[0] + ar[0] + wwr[0], a_s[1] + ar[1] + wwr[1], a_s[2] + ar[2] + wwr[2])
        i_alpha = vec3.rotated_inertia_times(r, self._inertia, alpha)
        wiw = vec3.cross(w, vec3.rotated_inertia_times(r, self._inertia, w))
        return a_c, (i_alpha[0] + wiw[0], i_alpha[1] + wiw[1], i_alpha[2] + wiw[2])

    def payload_load(self, sensor_rotation, sensor_twist: Sequence[float] | None = None,
                     sensor_accel: Sequence[float] | None = None) -> np.ndarray:
        """The raw wrench (sensor frame) the payload alone exerts in this motion: what
        ``contact_wrench`` maps to zero contact (noise aside)."""
        r = _rows(sensor_rotation)
        f_w, tau_w = self._weight, (0.0, 0.0, 0.0)
        if self.inertial and sensor_twist is not None and sensor_accel is not None:
            a_c, load = self._inertial(r, sensor_twist, sensor_accel)
            m = self.mass
            f_w = (f_w[0] - m * a_c[0], f_w[1] - m * a_c[1], f_w[2] - m * a_c[2])
            tau_w = (-load[0], -load[1], -load[2])
        f_s = vec3.mat_t_vec(r, f_w)
        t_s = vec3.mat_t_vec(r, tau_w)
        rf = vec3.cross(self._com, f_s)
        return np.array([*f_s, rf[0] + t_s[0], rf[1] + t_s[1], rf[2] + t_s[2]])

    def contact_wrench(self, raw_sensor: Sequence[float], sensor_rotation,
                       sensor_twist: Sequence[float] | None = None,
                       sensor_accel: Sequence[float] | None = None) -> list[float]:
        """Contact wrench on the mock-up (world axes, torque about its COM), plus noise.

        ``sensor_twist`` [v_S; ω] and ``sensor_accel`` [a_S; α]: the sensor frame's
        motion in world axes (both needed for the inertial compensation).
        """
        r = _rows(sensor_rotation)
        f_s, tau_s = raw_sensor[0:3], raw_sensor[3:6]
        rf = vec3.mat_vec(r, f_s)
        g = self._weight
        f_c = [rf[0] - g[0], rf[1] - g[1], rf[2] - g[2]]
        cf = vec3.cross(self._com, f_s)
        tau_c = list(vec3.mat_vec(r, (tau_s[0] - cf[0], tau_s[1] - cf[1], tau_s[2] - cf[2])))
        if self.inertial and sensor_twist is not None and sensor_accel is not None:
            a_c, load = self._inertial(r, sensor_twist, sensor_accel)
            m = self.mass
            f_c = [f_c[0] + m * a_c[0], f_c[1] + m * a_c[1], f_c[2] + m * a_c[2]]
            tau_c = [tau_c[0] + load[0], tau_c[1] + load[1], tau_c[2] + load[2]]
        s, z = self._std, self._noise()
        return [f_c[0] + s[0] * z[0], f_c[1] + s[1] * z[1], f_c[2] + s[2] * z[2],
                tau_c[0] + s[3] * z[3], tau_c[1] + s[4] * z[4], tau_c[2] + s[5] * z[5]]
