"""Mass-spring-damper operator: the hand a point mass M held by B, K towards the intention's
target p_T, gripping the handle. Pure, scalar.

    M·ẍ_h = −K(x_h − p_T) − B·ẋ_h − F_g,   F_g = K_g(x_h − x_handle) + B_g(ẋ_h − ẋ_handle)
F_g is the force on the handle (semi-implicit Euler). Defaults M 0.55 kg, B 6.5 N·s/m,
K 135 N/m: the issue's measured human fit. Through the stiff grip the handle feels ≈ M, B, K.
"""

from __future__ import annotations

from oossim_ros.blocks.telepresence.intention import MinJerkTarget
from oossim_ros.config.blocks import OperatorConfig


class MsdOperator:
    """Same interface as ``ArmOperator``."""

    def __init__(self, config: OperatorConfig, handle_position=(0.0, 0.0, 0.0)):
        c = self.config = config
        self.period = c.control_period
        self.m, self.b, self.k = c.msd_mass, c.msd_damping, c.msd_stiffness
        self.k_grip, self.b_grip = c.grip_stiffness, c.grip_damping
        self.x = [float(v) for v in handle_position]
        self.v = [0.0, 0.0, 0.0]
        self.t = 0.0
        self.c0 = c.co_contraction
        self.intention = MinJerkTarget(c.target)
        self.reach_duration = c.reach_duration
        self.force = (0.0, 0.0, 0.0)

    def set_target(self, target, duration: float | None = None) -> None:
        self.intention.set(target, self.t, self.reach_duration if duration is None else duration)

    def set_co_contraction(self, c0: float) -> None:
        """No muscles: kept for the interface."""
        self.c0 = float(c0)

    def step(self, position, velocity) -> tuple[float, float, float]:
        T = self.period
        self.t += T
        p = self.intention.at(self.t)
        x, v = self.x, self.v
        f = []
        for i in range(3):
            fg = self.k_grip * (x[i] - position[i]) + self.b_grip * (v[i] - velocity[i])
            v[i] += T * (-self.k * (x[i] - p[i]) - self.b * v[i] - fg) / self.m
            x[i] += T * v[i]
            f.append(fg)
        self.force = (f[0], f[1], f[2])
        return self.force

    @property
    def hand(self) -> tuple[float, float, float]:
        return (self.x[0], self.x[1], self.x[2])
