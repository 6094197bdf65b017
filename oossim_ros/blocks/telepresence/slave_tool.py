"""The slave: a Cartesian velocity-controlled tool point against its environment. Pure, scalar.

The robot's set-point filter, a first-order lag τ·v̇_f + v_f = v_m(rx) (``lag``), smooths the
received velocity; the slave's passivity controller corrects the filtered velocity and the
tool moves with the corrected velocity (x_t += T·v_s). So the lag is part of the channel the
TDPA observes, and the slave's port (v_s, F_e) is the environment's own.
Environment: free space, or a wall facing −x at x_w:
    F_e = (−max(K_e·p + B_e·ẋ_t, 0), 0, 0) while p = x_t − x_w > 0 (it never pulls),
ẋ_t: the last step's velocity. Sampled with the tool as a velocity source, the wall is
passive while B_e ≥ K_e·T/2 (Colgate & Schenkel), which the config checks.
"""

from __future__ import annotations

import math

from oossim_ros.config.blocks import ToolConfig


class ToolPoint:
    """``filter(v)``: the lagged set-point; ``force()``: F_e now; ``step(v_s)``: one period."""

    def __init__(self, config: ToolConfig):
        c = self.config = config
        self.period = T = c.control_period
        self.gain = 1.0 - math.exp(-T / c.lag) if c.lag > 0 else 1.0
        self.position = tuple(float(v) for v in c.initial_position)
        self.velocity = (0.0, 0.0, 0.0)
        self.filtered = (0.0, 0.0, 0.0)
        self.set_environment(c.environment, c.wall_position, c.wall_stiffness, c.wall_damping)

    def set_environment(self, kind: str, position: float, stiffness: float,
                        damping: float) -> None:
        if kind not in ('free', 'wall'):
            raise ValueError(f"environment must be 'free' or 'wall', got {kind!r}")
        self.wall = kind == 'wall'
        self.wall_position, self.ke, self.be = position, stiffness, damping

    def filter(self, velocity) -> tuple[float, float, float]:
        """v_f += (v − v_f)·(1 − e^(−T/τ))."""
        g, f = self.gain, self.filtered
        self.filtered = f = (f[0] + g * (velocity[0] - f[0]), f[1] + g * (velocity[1] - f[1]),
                             f[2] + g * (velocity[2] - f[2]))
        return f

    def force(self) -> tuple[float, float, float]:
        """F_e: the environment on the tool."""
        if self.wall:
            p = self.position[0] - self.wall_position
            if p > 0.0:
                f = self.ke * p + self.be * self.velocity[0]
                if f > 0.0:
                    return (-f, 0.0, 0.0)
        return (0.0, 0.0, 0.0)

    def step(self, velocity) -> None:
        T, x = self.period, self.position
        self.velocity = v = (velocity[0], velocity[1], velocity[2])
        self.position = (x[0] + T * v[0], x[1] + T * v[1], x[2] + T * v[2])
