"""Free-floating 6-DoF rigid body (the simulated satellite): Euler, passive, reference. Pure.

State: COM position x and linear momentum p (world), attitude quaternion q (body to
world), body angular velocity ω; input each sample: contact force f and torque τ (world
axes, about the COM; τ_b in body axes). T: the step, I: body inertia, H: kinetic energy.
At sample k the wrench F(k) is measured at x(k) and the step computes v(k+1), rendered
during [k, k+1]:
    euler:  p += T·f,  ω += T·I⁻¹·(τ_b − ω × I·ω),  x += T·v(k+1),  q = q ⊗ exp(T·ω(k+1))
Energy observer, one per port (translation, rotation; v(k) rendered on [k−1, k]):
    E_obs(k) = Σ_{j≤k} T·F(j)ᵀv(j) − (H(k) − H(0))
passive: a negative E_obs is removed by a damper on S = span{f(k−1), f(k)},
v_c = v − β·P_S v with β = 1 − √(1 + E_obs/H(P_S v)) (else ``guarded``); the gyroscopic
gain is rescaled away at once. reference: translation exact for the held force, rotation
RK4, ``substeps`` per sample.
Derivation and the choices made: docs/physics.md#satellite-rigid-body
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from oossim_ros.blocks import rotation

INTEGRATORS = ('euler', 'passive', 'reference')


@dataclass
class BodyState:
    position: np.ndarray      # x, world, m
    orientation: np.ndarray   # q, w x y z, body -> world
    momentum: np.ndarray      # p, world, kg·m/s
    omega_body: np.ndarray    # ω, body frame, rad/s


def _damp(u: np.ndarray, deficit: float, directions: tuple[np.ndarray, ...],
          metric: np.ndarray, eps: float) -> tuple[np.ndarray, float, bool]:
    """Remove exactly `deficit` of ½uᵀGu from u's G-projection on span(directions).

    Returns (corrected u, β, done); done is False if the span is empty or holds too little
    energy (then as much as possible is removed)."""
    a = np.column_stack(directions)
    basis, sv, _ = np.linalg.svd(a, full_matrices=False)
    basis = basis[:, sv > max(eps, 1e-9 * sv[0])]
    if basis.shape[1] == 0:
        return u, 0.0, False
    proj = basis @ np.linalg.solve(basis.T @ metric @ basis, basis.T @ metric @ u)
    h_s = 0.5 * float(proj @ metric @ proj)
    if h_s <= deficit:
        return u - proj, 1.0, deficit - h_s <= 1e-12 * h_s
    beta = 1.0 - np.sqrt(1.0 - deficit / h_s)
    return u - beta * proj, float(beta), True


class RigidBody:
    """Rigid body with mass m and full inertia tensor I (body frame, about the COM).

    After each `step`: `observer` = E_obs per port [translation, rotation] (J) and
    `observed_energy` its sum; `dissipated_energy` (J, cumulative); `beta` = [β_t, β_r],
    the fraction of the velocity component in the damper's subspace removed this step
    (β_r includes the gyroscopic rescale); `guarded` = steps whose needed correction could
    not be completed (deficit left pending).
    """

    direction_eps = 1e-9   # N, N·m: wrench samples below this give no damper direction
    rounding = 1e-12       # relative E_obs deficit ignored as floating-point rounding

    def __init__(self, mass: float, inertia: np.ndarray, position, orientation, twist_world,
                 integrator: str = 'euler', substeps: int = 20):
        inertia = np.asarray(inertia, float).reshape(3, 3)
        if mass <= 0 or not np.isfinite(mass):
            raise ValueError(f'mass must be > 0, got {mass}')
        if not np.allclose(inertia, inertia.T) or np.any(np.linalg.eigvalsh(inertia) <= 0):
            raise ValueError(f'inertia must be symmetric positive definite, got {inertia.tolist()}')
        if integrator not in INTEGRATORS:
            raise ValueError(f'integrator must be one of {INTEGRATORS}, got {integrator!r}')
        if substeps < 1:
            raise ValueError(f'substeps must be >= 1, got {substeps}')
        self.mass = float(mass)
        self.inertia = inertia
        self.inertia_inv = np.linalg.inv(inertia)
        self.integrator, self.substeps = integrator, int(substeps)
        q = rotation.normalize(np.asarray(orientation, float))
        twist = np.asarray(twist_world, float)
        self.state = BodyState(np.asarray(position, float).copy(), q, self.mass * twist[:3],
                               rotation.to_matrix(q).T @ twist[3:])
        self._h0 = self._energies()
        self._port = np.zeros(2)              # Σ T·F(j)ᵀv(j), Σ T·τ_b(j)ᵀω(j)
        self._dissipated = np.zeros(2)
        self._prev_wrench = np.zeros(6)
        self._prev_dt: float | None = None
        self.observer = np.zeros(2)           # E_obs per port [translation, rotation], J
        self.beta = np.zeros(2)
        self.guarded = 0

    @property
    def rotation(self) -> np.ndarray:
        return rotation.to_matrix(self.state.orientation)

    @property
    def velocity(self) -> np.ndarray:
        return self.state.momentum / self.mass

    @property
    def observed_energy(self) -> float:
        """E_obs (J), both ports; < 0 means the integrator created energy."""
        return float(self.observer.sum())

    @property
    def dissipated_energy(self) -> float:
        """Cumulative energy removed by the passive corrections (J)."""
        return float(self._dissipated.sum())

    def twist_world(self) -> np.ndarray:
        """[v; ω] with ω in world axes."""
        return np.concatenate((self.velocity, self.rotation @ self.state.omega_body))

    def _energies(self) -> np.ndarray:
        """Stored energy per port: [½pᵀp/m, ½ωᵀIω]."""
        s = self.state
        return np.array([0.5 * float(s.momentum @ s.momentum) / self.mass,
                         0.5 * float(s.omega_body @ self.inertia @ s.omega_body)])

    def kinetic_energy(self) -> float:
        """H = ½ pᵀp/m + ½ ωᵀIω."""
        return float(self._energies().sum())

    def angular_momentum_world(self) -> np.ndarray:
        return self.rotation @ (self.inertia @ self.state.omega_body)

    def step(self, wrench_world: np.ndarray, dt: float) -> None:
        """Advance one sample with `self.integrator`; updates the observer attributes."""
        w = np.asarray(wrench_world, float)
        s, rot = self.state, self.rotation
        tau_b = rot.T @ w[3:]
        t_prev = dt if self._prev_dt is None else self._prev_dt
        self._port += t_prev * np.array([w[:3] @ self.velocity, tau_b @ s.omega_body])
        self.beta = np.zeros(2)
        if self.integrator == 'passive':
            self._correct(w, rot.T @ self._prev_wrench[3:], tau_b)
        self.observer = self._port - (self._energies() - self._h0)
        if self.integrator == 'euler':
            self.step_euler(w, dt)
        elif self.integrator == 'passive':
            self._step_passive(w, tau_b, dt)
        else:
            self._step_reference(w, dt)
        self._prev_wrench, self._prev_dt = w.copy(), float(dt)

    def _correct(self, w: np.ndarray, tau_prev_b: np.ndarray, tau_b: np.ndarray) -> None:
        """Passive damper on the carried state: bring each negative E_obs back to 0."""
        s = self.state
        h_before = self._energies()
        e_obs = self._port - (h_before - self._h0)
        e_obs[e_obs > -self.rounding * np.maximum(h_before, self._h0)] = 0.0
        done = [True, True]
        if e_obs[0] < 0:
            v, self.beta[0], done[0] = _damp(self.velocity, -e_obs[0],
                                             (self._prev_wrench[:3], w[:3]),
                                             self.mass * np.eye(3), self.direction_eps)
            s.momentum = self.mass * v
        if e_obs[1] < 0:
            s.omega_body, self.beta[1], done[1] = _damp(s.omega_body, -e_obs[1],
                                                        (tau_prev_b, tau_b), self.inertia,
                                                        self.direction_eps)
        self.guarded += not all(done)
        self._dissipated += h_before - self._energies()

    def step_euler(self, wrench_world: np.ndarray, dt: float) -> None:
        """Advance one sample with the wrench held constant (explicit Euler)."""
        s = self.state
        f, tau_world = wrench_world[:3], wrench_world[3:]
        tau_body = self.rotation.T @ tau_world
        chi = tau_body - rotation.cross(s.omega_body, self.inertia @ s.omega_body)
        s.momentum = s.momentum + dt * f
        s.omega_body = s.omega_body + dt * (self.inertia_inv @ chi)
        s.position = s.position + dt * self.velocity
        s.orientation = rotation.integrate_body(s.orientation, s.omega_body, dt)

    def _step_passive(self, w: np.ndarray, tau_b: np.ndarray, dt: float) -> None:
        """Euler, with the gyroscopic predictor rescaled to the energy it started from."""
        s, inertia = self.state, self.inertia
        omega = s.omega_body
        h = 0.5 * float(omega @ inertia @ omega)
        omega_g = omega - dt * (self.inertia_inv @ rotation.cross(omega, inertia @ omega))
        h_g = 0.5 * float(omega_g @ inertia @ omega_g)
        if h_g > h > 0.0:
            scale = np.sqrt(h / h_g)
            omega_g = scale * omega_g
            self._dissipated[1] += h_g - 0.5 * float(omega_g @ inertia @ omega_g)
            self.beta[1] = 1.0 - (1.0 - self.beta[1]) * scale
        s.momentum = s.momentum + dt * w[:3]
        s.omega_body = omega_g + dt * (self.inertia_inv @ tau_b)
        s.position = s.position + dt * self.velocity
        s.orientation = rotation.integrate_body(s.orientation, s.omega_body, dt)

    def _step_reference(self, w: np.ndarray, dt: float) -> None:
        """Exact translation for the held force; RK4 substeps for the rotation."""
        s = self.state
        f, tau_world = w[:3], w[3:]
        s.position = s.position + dt * self.velocity + 0.5 * dt ** 2 * f / self.mass
        s.momentum = s.momentum + dt * f

        torque = bool(np.any(tau_world))

        def rates(q: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            chi = -rotation.cross(omega, self.inertia @ omega)
            if torque:
                chi += rotation.to_matrix(q / np.sqrt(q @ q)).T @ tau_world
            domega = self.inertia_inv @ chi
            return 0.5 * rotation.multiply(q, np.concatenate(([0.0], omega))), domega

        h, q, omega = dt / self.substeps, s.orientation, s.omega_body
        for _ in range(self.substeps):
            k1 = rates(q, omega)
            k2 = rates(q + 0.5 * h * k1[0], omega + 0.5 * h * k1[1])
            k3 = rates(q + 0.5 * h * k2[0], omega + 0.5 * h * k2[1])
            k4 = rates(q + h * k3[0], omega + h * k3[1])
            q = rotation.normalize(q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]))
            omega = omega + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        s.orientation, s.omega_body = q, omega
