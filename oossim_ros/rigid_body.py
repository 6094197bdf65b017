"""Free-floating 6-DoF rigid body (the simulated satellite), explicit Euler. Pure.

State: COM position x and linear momentum p in the world frame, attitude quaternion q
(body to world), body angular velocity ω. Input each sample: the contact wrench on the
body, force f in world axes and torque τ in world axes about the COM.

Explicit Euler, with the wrench F(k) measured at sample k and the twist commanded for
the interval [k, k+1]:
    p(k+1) = p(k) + T·f(k)                       (m·dv/dt = f)
    ω(k+1) = ω(k) + T·I⁻¹·χ(k),  χ = τ_b − ω × I·ω  (Euler's equations, body frame)
    x(k+1) = x(k) + T·v(k+1),    q(k+1) = q(k) ⊗ exp(T·ω(k+1))
The pose follows the commanded (new) twist, as the robot that renders it does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import rotation


@dataclass
class BodyState:
    position: np.ndarray      # x, world, m
    orientation: np.ndarray   # q, w x y z, body -> world
    momentum: np.ndarray      # p, world, kg·m/s
    omega_body: np.ndarray    # ω, body frame, rad/s


class RigidBody:
    """Rigid body with mass m and full inertia tensor I (body frame, about the COM)."""

    def __init__(self, mass: float, inertia: np.ndarray, position, orientation, twist_world):
        inertia = np.asarray(inertia, float).reshape(3, 3)
        if mass <= 0 or not np.isfinite(mass):
            raise ValueError(f'mass must be > 0, got {mass}')
        if not np.allclose(inertia, inertia.T) or np.any(np.linalg.eigvalsh(inertia) <= 0):
            raise ValueError(f'inertia must be symmetric positive definite, got {inertia.tolist()}')
        self.mass = float(mass)
        self.inertia = inertia
        self.inertia_inv = np.linalg.inv(inertia)
        q = rotation.normalize(np.asarray(orientation, float))
        twist = np.asarray(twist_world, float)
        self.state = BodyState(np.asarray(position, float).copy(), q, self.mass * twist[:3],
                               rotation.to_matrix(q).T @ twist[3:])

    @property
    def rotation(self) -> np.ndarray:
        return rotation.to_matrix(self.state.orientation)

    @property
    def velocity(self) -> np.ndarray:
        return self.state.momentum / self.mass

    def twist_world(self) -> np.ndarray:
        """[v; ω] with ω in world axes."""
        return np.concatenate((self.velocity, self.rotation @ self.state.omega_body))

    def kinetic_energy(self) -> float:
        """H = ½ pᵀp/m + ½ ωᵀIω."""
        s = self.state
        return 0.5 * float(s.momentum @ s.momentum) / self.mass + \
            0.5 * float(s.omega_body @ self.inertia @ s.omega_body)

    def angular_momentum_world(self) -> np.ndarray:
        return self.rotation @ (self.inertia @ self.state.omega_body)

    def step_euler(self, wrench_world: np.ndarray, dt: float) -> None:
        """Advance one sample with the wrench held constant (explicit Euler)."""
        s = self.state
        f, tau_world = wrench_world[:3], wrench_world[3:]
        tau_body = self.rotation.T @ tau_world
        chi = tau_body - np.cross(s.omega_body, self.inertia @ s.omega_body)
        s.momentum = s.momentum + dt * f
        s.omega_body = s.omega_body + dt * (self.inertia_inv @ chi)
        s.position = s.position + dt * self.velocity
        s.orientation = rotation.integrate_body(s.orientation, s.omega_body, dt)
