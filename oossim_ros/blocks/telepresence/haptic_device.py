"""The haptic device at the ground station: a 3-DoF desk device's handle. Pure, scalar.

    M·ẍ + B·ẋ = F_hand + sat(F_cmd) + F_wall      (semi-implicit Euler)
sat scales the command down to ‖F_cmd‖ ≤ F_max. Workspace: a cylinder about z of radius R
and height H, centred on the origin; its walls are unilateral springs-dampers,
F_wall = −max(K_w·p + B_w·ṗ, 0)·n (p: penetration, n: outward normal), passive when sampled
while B_w ≥ K_w·T/2 (Colgate & Schenkel), which the config checks.
Values: the Force Dimension omega.3 (its published specification: workspace ∅160 × 110 mm,
continuous force 12 N) → R 0.08 m, H 0.11 m, F_max 12 N. Not published, chosen: effective
mass M 0.2 kg (the order of delta-type desk devices), damping B 0.5 N·s/m, walls K_w 10 kN/m,
B_w 20 N·s/m.
"""

from __future__ import annotations

import math

from oossim_ros.config.blocks import HapticDeviceConfig


def saturate(f: tuple[float, float, float], limit: float) -> tuple[float, float, float]:
    """f scaled down to ‖f‖ ≤ limit (direction kept)."""
    n2 = f[0] * f[0] + f[1] * f[1] + f[2] * f[2]
    if n2 <= limit * limit:
        return f
    s = limit / math.sqrt(n2)
    return (f[0] * s, f[1] * s, f[2] * s)


class HapticDevice:
    """``step(F_hand, F_cmd)`` moves the handle one period; ``position``, ``velocity``."""

    def __init__(self, config: HapticDeviceConfig):
        c = self.config = config
        self.period = c.control_period
        self.m, self.b = c.device_mass, c.device_damping
        self.radius, self.half_height = c.workspace_radius, 0.5 * c.workspace_height
        self.kw, self.bw, self.limit = c.wall_stiffness, c.wall_damping, c.force_limit
        self.position = tuple(float(v) for v in c.initial_position)
        self.velocity = (0.0, 0.0, 0.0)
        self.wall_force = (0.0, 0.0, 0.0)
        self.applied = (0.0, 0.0, 0.0)      # the command as displayed (saturated)

    def _walls(self, x, v) -> tuple[float, float, float]:
        fx = fy = fz = 0.0
        r2 = x[0] * x[0] + x[1] * x[1]
        if r2 > self.radius * self.radius:
            r = math.sqrt(r2)
            nx, ny = x[0] / r, x[1] / r
            f = self.kw * (r - self.radius) + self.bw * (v[0] * nx + v[1] * ny)
            if f > 0.0:
                fx, fy = -f * nx, -f * ny
        h = self.half_height
        if x[2] > h or x[2] < -h:
            n = 1.0 if x[2] > h else -1.0
            f = self.kw * (abs(x[2]) - h) + self.bw * v[2] * n
            if f > 0.0:
                fz = -f * n
        return (fx, fy, fz)

    @property
    def compliance(self) -> float:
        """c = T/M: the velocity change per N of command over a step."""
        return self.period / self.m

    def free_velocity(self, hand_force) -> tuple[float, float, float]:
        """v(k+1) without the command: v + T·(F_hand + F_wall − B·v)/M (the master's exact
        observer: v(k+1) = v_f + c·F_cmd)."""
        T, m, b = self.period, self.m, self.b
        x, v = self.position, self.velocity
        fw = self._walls(x, v)
        return tuple(v[i] + T * (hand_force[i] + fw[i] - b * v[i]) / m for i in range(3))

    def step(self, hand_force, command) -> None:
        T, m, b = self.period, self.m, self.b
        x, v = self.position, self.velocity
        fc = self.applied = saturate(command, self.limit)
        fw = self.wall_force = self._walls(x, v)
        v = tuple(v[i] + T * (hand_force[i] + fc[i] + fw[i] - b * v[i]) / m for i in range(3))
        self.velocity = v
        self.position = (x[0] + T * v[0], x[1] + T * v[1], x[2] + T * v[2])
