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

import math
from dataclasses import dataclass

import numpy as np

from oossim_ros.blocks import rotation, vec3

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
    not be completed (deficit left pending). The state is kept as floats (``state``:
    a copy as arrays).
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
        self._I = tuple(inertia.reshape(-1).tolist())              # I, row-major
        self._I_inv = tuple(self.inertia_inv.reshape(-1).tolist())
        self.integrator, self.substeps = integrator, int(substeps)
        q = rotation.normalize(np.asarray(orientation, float))
        twist = np.asarray(twist_world, float)
        self._set_state(np.asarray(position, float).tolist(), q.tolist(),
                        (self.mass * twist[:3]).tolist(),
                        (rotation.to_matrix(q).T @ twist[3:]).tolist())
        self._h0 = self._energies()
        self._port = [0.0, 0.0]               # Σ T·F(j)ᵀv(j), Σ T·τ_b(j)ᵀω(j)
        self._dissipated = [0.0, 0.0]
        self._prev_wrench = (0.0,) * 6
        self._prev_dt: float | None = None
        self._observer = [0.0, 0.0]           # E_obs per port [translation, rotation], J
        self._beta = [0.0, 0.0]
        self.guarded = 0

    def _set_state(self, x, q, p, w) -> None:
        """Position x, attitude q (w x y z), momentum p, body rate ω as floats."""
        self._x, self._q, self._p, self._w = list(x), tuple(q), list(p), list(w)
        self._R = vec3.quat_matrix(self._q)

    @property
    def state(self) -> BodyState:
        """A copy of the state as arrays."""
        return BodyState(np.array(self._x), np.array(self._q), np.array(self._p),
                         np.array(self._w))

    def pose_floats(self) -> tuple[list[float], tuple[float, ...]]:
        """(position x, attitude q w x y z) as floats."""
        return list(self._x), self._q

    def beta_floats(self) -> tuple[float, float]:
        """(β_t, β_r) of the last step."""
        return self._beta[0], self._beta[1]

    @property
    def observer(self) -> np.ndarray:
        return np.array(self._observer)

    @property
    def beta(self) -> np.ndarray:
        return np.array(self._beta)

    @property
    def rotation(self) -> np.ndarray:
        return np.reshape(self._R, (3, 3))

    @property
    def velocity(self) -> np.ndarray:
        return np.array(self._velocity())

    def _velocity(self) -> list[float]:
        m = self.mass
        return [self._p[0] / m, self._p[1] / m, self._p[2] / m]

    @property
    def observed_energy(self) -> float:
        """E_obs (J), both ports; < 0 means the integrator created energy."""
        return self._observer[0] + self._observer[1]

    @property
    def dissipated_energy(self) -> float:
        """Cumulative energy removed by the passive corrections (J)."""
        return self._dissipated[0] + self._dissipated[1]

    def twist_world(self) -> np.ndarray:
        """[v; ω] with ω in world axes."""
        return np.array(self.twist_list())

    def twist_list(self) -> list[float]:
        """``twist_world`` as floats."""
        return [*self._velocity(), *vec3.mat_vec(self._R, self._w)]

    def _energies(self) -> list[float]:
        """Stored energy per port: [½pᵀp/m, ½ωᵀIω]."""
        p, w = self._p, self._w
        return [0.5 * vec3.dot(p, p) / self.mass, 0.5 * vec3.dot(w, vec3.mat_vec(self._I, w))]

    def kinetic_energy(self) -> float:
        """H = ½ pᵀp/m + ½ ωᵀIω."""
        e = self._energies()
        return e[0] + e[1]

    def angular_momentum_world(self) -> np.ndarray:
        return np.array(vec3.mat_vec(self._R, vec3.mat_vec(self._I, self._w)))

    def step(self, wrench_world, dt: float) -> None:
        """Advance one sample with `self.integrator`; updates the observer attributes."""
        w = tuple(float(x) for x in wrench_world)
        R = self._R
        tau_b = vec3.mat_t_vec(R, w[3:])
        t_prev = dt if self._prev_dt is None else self._prev_dt
        port = self._port
        port[0] += t_prev * vec3.dot(w[:3], self._velocity())
        port[1] += t_prev * vec3.dot(tau_b, self._w)
        self._beta = [0.0, 0.0]
        if self.integrator == 'passive':
            self._correct(w, vec3.mat_t_vec(R, self._prev_wrench[3:]), tau_b)
        h = self._energies()
        self._observer = [port[0] - (h[0] - self._h0[0]), port[1] - (h[1] - self._h0[1])]
        if self.integrator == 'euler':
            self._euler(w, tau_b, dt)
        elif self.integrator == 'passive':
            self._step_passive(w, tau_b, dt)
        else:
            self._step_reference(w, dt)
        self._prev_wrench, self._prev_dt = w, float(dt)

    def _correct(self, w, tau_prev_b, tau_b) -> None:
        """Passive damper on the carried state: bring each negative E_obs back to 0."""
        h_before = self._energies()
        e_obs = [self._port[i] - (h_before[i] - self._h0[i]) for i in range(2)]
        for i in range(2):
            if e_obs[i] > -self.rounding * max(h_before[i], self._h0[i]):
                e_obs[i] = 0.0
        done = [True, True]
        if e_obs[0] < 0:
            v, self._beta[0], done[0] = _damp(self.velocity, -e_obs[0],
                                              (np.array(self._prev_wrench[:3]),
                                               np.array(w[:3])),
                                              self.mass * np.eye(3), self.direction_eps)
            self._p = (self.mass * v).tolist()
        if e_obs[1] < 0:
            omega, self._beta[1], done[1] = _damp(np.array(self._w), -e_obs[1],
                                                  (np.array(tau_prev_b), np.array(tau_b)),
                                                  self.inertia, self.direction_eps)
            self._w = omega.tolist()
        self.guarded += not all(done)
        h_after = self._energies()
        self._dissipated = [self._dissipated[i] + h_before[i] - h_after[i] for i in range(2)]

    def step_euler(self, wrench_world, dt: float) -> None:
        """Advance one sample with the wrench held constant (explicit Euler)."""
        w = tuple(float(x) for x in wrench_world)
        self._euler(w, vec3.mat_t_vec(self._R, w[3:]), dt)

    def _euler(self, w, tau_b, dt: float) -> None:
        om = self._w
        gyro = vec3.cross(om, vec3.mat_vec(self._I, om))
        dw = vec3.mat_vec(self._I_inv, (tau_b[0] - gyro[0], tau_b[1] - gyro[1],
                                        tau_b[2] - gyro[2]))
        self._advance(w, [om[0] + dt * dw[0], om[1] + dt * dw[1], om[2] + dt * dw[2]], dt)

    def _advance(self, w, omega_new, dt: float) -> None:
        """p += T·f, ω = ω_new, x += T·v(k+1), q = q ⊗ exp(T·ω(k+1))."""
        p = self._p
        self._p = [p[0] + dt * w[0], p[1] + dt * w[1], p[2] + dt * w[2]]
        self._w = omega_new
        v, x = self._velocity(), self._x
        self._x = [x[0] + dt * v[0], x[1] + dt * v[1], x[2] + dt * v[2]]
        self._q = vec3.quat_integrate_body(self._q, omega_new, dt)
        self._R = vec3.quat_matrix(self._q)

    def _step_passive(self, w, tau_b, dt: float) -> None:
        """Euler, with the gyroscopic predictor rescaled to the energy it started from."""
        I, om = self._I, self._w
        h = 0.5 * vec3.dot(om, vec3.mat_vec(I, om))
        d = vec3.mat_vec(self._I_inv, vec3.cross(om, vec3.mat_vec(I, om)))
        og = [om[0] - dt * d[0], om[1] - dt * d[1], om[2] - dt * d[2]]
        h_g = 0.5 * vec3.dot(og, vec3.mat_vec(I, og))
        if h_g > h > 0.0:
            scale = math.sqrt(h / h_g)
            og = [scale * x for x in og]
            self._dissipated[1] += h_g - 0.5 * vec3.dot(og, vec3.mat_vec(I, og))
            self._beta[1] = 1.0 - (1.0 - self._beta[1]) * scale
        a = vec3.mat_vec(self._I_inv, tau_b)
        self._advance(w, [og[0] + dt * a[0], og[1] + dt * a[1], og[2] + dt * a[2]], dt)

    def _step_reference(self, w, dt: float) -> None:
        """Exact translation for the held force; RK4 substeps for the rotation."""
        f, tau_world = np.array(w[:3]), np.array(w[3:])
        m = self.mass
        self._x = (np.array(self._x) + dt * self.velocity + 0.5 * dt ** 2 * f / m).tolist()
        self._p = (np.array(self._p) + dt * f).tolist()

        torque = bool(np.any(tau_world))

        def rates(q: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            chi = -rotation.cross(omega, self.inertia @ omega)
            if torque:
                chi += rotation.to_matrix(q / np.sqrt(q @ q)).T @ tau_world
            domega = self.inertia_inv @ chi
            return 0.5 * rotation.multiply(q, np.concatenate(([0.0], omega))), domega

        h, q, omega = dt / self.substeps, np.array(self._q), np.array(self._w)
        for _ in range(self.substeps):
            k1 = rates(q, omega)
            k2 = rates(q + 0.5 * h * k1[0], omega + 0.5 * h * k1[1])
            k3 = rates(q + 0.5 * h * k2[0], omega + 0.5 * h * k2[1])
            k4 = rates(q + h * k3[0], omega + h * k3[1])
            q = rotation.normalize(q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]))
            omega = omega + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        self._q, self._w = tuple(q.tolist()), omega.tolist()
        self._R = vec3.quat_matrix(self._q)
