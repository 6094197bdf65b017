"""The operator's arm: planar two-link arm (shoulder q₁, elbow q₂) in the horizontal plane,
driven by Arm26's six Hill-type muscles (``muscle``), holding the handle. Pure, scalar.

Frames: arm frame at the shoulder, x forward, y left, z up; the device frame has the same
axes with its origin at the hand of the nominal posture q* (``posture``, default −0.4, 2.0
rad: hand 0.26 m forward, 0.19 m left of the shoulder, in front of the chest; along x the
arm's endpoint mass is its smallest, 0.78 kg). The arm is supported against gravity (a
planar manipulandum posture); out of the plane (z) the hand is the msd operator's
mass-spring-damper.
Segments (Arm26, r_humerus and r_ulna_radius_hand): m₁ 1.8646 kg, I₁ 0.013193 kg·m²
(transverse), l₁ 0.2904 m, c₁ 0.1805 m; m₂ 1.5343 kg, I₂ 0.020062 kg·m², c₂ 0.1815 m; the
grip l₂ = 0.30 m from the elbow (chosen: forearm ≈ 0.24 m plus the palm).
Dynamics:  M(q)·q̈ + C(q, q̇) = Σᵢ rᵢ·Fᵢ − Jᵀ·F_g,   with
    M₁₁ = I₁ + I₂ + m₁c₁² + m₂(l₁² + c₂² + 2l₁c₂cos q₂), M₁₂ = I₂ + m₂(c₂² + l₁c₂cos q₂),
    M₂₂ = I₂ + m₂c₂², h = m₂l₁c₂ sin q₂, C = (−h(2q̇₁q̇₂ + q̇₂²), h·q̇₁²)
(semi-implicit Euler). Muscle i: l̃ᵢ(q) = l̃* − (r_sᵢ(q₁ − q₁*) + r_eᵢ(q₂ − q₂*))/(l_opt cos α₀)
(rigid tendon, l̃* = ``fiber_length`` at q*), ṽᵢ = (dl̃ᵢ/dt)/v_max.
Command (equilibrium-point intention with a delayed, gain-scaled stretch reflex):
    uᵢ(t) = clip(a₀ᵢ·(1 + G·(sᵢ(t − δ) − λᵢ)), 0, 1),   sᵢ = l̃ᵢ + μ·dl̃ᵢ/dt,
λᵢ = l̃ᵢ(q_T) at the joint target q_T (the hand target through the arm's inverse kinematics),
a₀ᵢ = c₀ + ffᵢ: the co-contraction c₀ plus the smallest non-negative feed-forward ffᵢ that
balances the static torques at q_T (shoulder by the biarticulars, then elbow by the
monoarticulars). Chosen: δ = 25 ms (short-latency spinal reflex, ≈ 20–30 ms in arm muscles),
G = 16, μ = 0.02 s: the reflex's stiffness scales with c₀ (the reflex response scales with
background activation); its velocity term offsets the delay's negative damping.
Grip: F_g = K_g(p_hand − x_handle) + B_g(v_hand − v_handle), the force on the handle.
"""

from __future__ import annotations

import math

from oossim_ros.blocks.telepresence.intention import MinJerkTarget
from oossim_ros.blocks.telepresence.muscle import (ARM26, V_MAX, activation_factors,
                                                   force_length, force_velocity, passive_elastic)
from oossim_ros.config.blocks import OperatorConfig

# Arm26 segments (see the module docstring)
M1, I1, L1, C1 = 1.864572, 0.013193, 0.2904, 0.180496
M2, I2, L2, C2 = 1.534315, 0.020062, 0.30, 0.181479


def forward(q1: float, q2: float) -> tuple[float, float]:
    """Hand position in the arm frame."""
    return (L1 * math.cos(q1) + L2 * math.cos(q1 + q2), L1 * math.sin(q1) + L2 * math.sin(q1 + q2))


def inverse(x: float, y: float) -> tuple[float, float]:
    """Joint angles of the hand at (x, y), elbow flexed (q₂ > 0); out of reach: stretched."""
    c2 = (x * x + y * y - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
    q2 = math.acos(min(max(c2, -1.0), 1.0))
    q1 = math.atan2(y, x) - math.atan2(L2 * math.sin(q2), L1 + L2 * math.cos(q2))
    return q1, q2


def mass_matrix(q2: float) -> tuple[float, float, float]:
    """(M₁₁, M₁₂, M₂₂)."""
    c = math.cos(q2)
    return (I1 + I2 + M1 * C1 * C1 + M2 * (L1 * L1 + C2 * C2 + 2.0 * L1 * C2 * c),
            I2 + M2 * (C2 * C2 + L1 * C2 * c), I2 + M2 * C2 * C2)


def endpoint_mass(q1: float, q2: float) -> tuple[float, float, float]:
    """Λ = (J M⁻¹ Jᵀ)⁻¹ as (Λxx, Λxy, Λyy)."""
    s1, s12, c1, c12 = math.sin(q1), math.sin(q1 + q2), math.cos(q1), math.cos(q1 + q2)
    j11, j12, j21, j22 = -L1 * s1 - L2 * s12, -L2 * s12, L1 * c1 + L2 * c12, L2 * c12
    m11, m12, m22 = mass_matrix(q2)
    d = m11 * m22 - m12 * m12
    i11, i12, i22 = m22 / d, -m12 / d, m11 / d
    a11 = j11 * (i11 * j11 + i12 * j12) + j12 * (i12 * j11 + i22 * j12)
    a12 = j11 * (i11 * j21 + i12 * j22) + j12 * (i12 * j21 + i22 * j22)
    a22 = j21 * (i11 * j21 + i12 * j22) + j22 * (i12 * j21 + i22 * j22)
    e = a11 * a22 - a12 * a12
    return a22 / e, -a12 / e, a11 / e


class ArmOperator:
    """``step(handle position, handle velocity)`` → the hand's force on the handle (3)."""

    def __init__(self, config: OperatorConfig, handle_position=(0.0, 0.0, 0.0)):
        c = self.config = config
        self.period = T = c.control_period
        self.q_ref = tuple(c.posture)
        self.hand_ref = forward(*self.q_ref)
        self.g_act, self.g_deact = activation_factors(T)
        self.gain, self.mu, self.l_ref = c.reflex_gain, c.reflex_velocity, c.fiber_length
        self.damping = c.fiber_damping
        self.k_grip, self.b_grip = c.grip_stiffness, c.grip_damping
        self.mz, self.bz, self.kz = c.msd_mass, c.msd_damping, c.msd_stiffness
        # per muscle: (F_max, r_s, r_e, r_s/(l_opt cos α0), r_e/(l_opt cos α0), v to ṽ)
        self._mus = [(m.f_max, m.r_shoulder, m.r_elbow,
                      m.r_shoulder / (m.l_opt * math.cos(m.pennation)),
                      m.r_elbow / (m.l_opt * math.cos(m.pennation)), 1.0 / V_MAX)
                     for m in ARM26]
        self.t = 0.0
        self.c0 = c.co_contraction
        x, y, z = (float(v) for v in handle_position)
        self.q1, self.q2 = inverse(x + self.hand_ref[0], y + self.hand_ref[1])
        self.w1 = self.w2 = 0.0
        self.z, self.vz = z, 0.0
        self.intention = MinJerkTarget(c.target)
        self.reach_duration = c.reach_duration
        self._set_reference(self.intention.goal)
        self.act = list(self.a0)
        n = int(round(c.reflex_delay / T))
        s = tuple(self._lengths(self.q1, self.q2))
        self._buf = [s] * n
        self._i = 0
        self.force = (0.0, 0.0, 0.0)

    # --- intention ----------------------------------------------------------------------------
    def set_target(self, target, duration: float | None = None) -> None:
        """Reach ``target`` (device frame) along a minimum-jerk path, then hold it."""
        self.intention.set(target, self.t, self.reach_duration if duration is None else duration)

    def set_co_contraction(self, c0: float) -> None:
        self.c0 = float(c0)
        self._set_reference(self.intention.at(self.t))

    def _lengths(self, q1: float, q2: float) -> list[float]:
        d1, d2, l0 = q1 - self.q_ref[0], q2 - self.q_ref[1], self.l_ref
        return [l0 - ks * d1 - ke * d2 for (_, _, _, ks, ke, _) in self._mus]

    def _set_reference(self, target) -> None:
        """λᵢ = l̃ᵢ(q_T) and a₀ᵢ = c₀ + ffᵢ at the target (see the module docstring)."""
        qt = inverse(target[0] + self.hand_ref[0], target[1] + self.hand_ref[1])
        self.z_target = target[2]
        lam = self.lam = self._lengths(*qt)
        fl = [force_length(v) for v in lam]
        fmax = [m[0] for m in self._mus]
        rs = [m[1] for m in self._mus]
        re = [m[2] for m in self._mus]
        c0 = self.c0
        f0 = [fmax[i] * (c0 * fl[i] + passive_elastic(lam[i])) for i in range(6)]
        ff = [0.0] * 6
        tau_s = sum(rs[i] * f0[i] for i in range(6))
        group = (0,) if tau_s > 0 else (1, 2)          # TRIlong, or BIClong + BICshort
        gain = sum(rs[i] * fmax[i] * fl[i] for i in group)
        if abs(gain) > 1e-12:
            for i in group:
                ff[i] = -tau_s / gain
        tau_e = sum(re[i] * (f0[i] + fmax[i] * ff[i] * fl[i]) for i in range(6))
        group = (3, 4) if tau_e > 0 else (5,)          # TRIlat + TRImed, or BRA
        gain = sum(re[i] * fmax[i] * fl[i] for i in group)
        if abs(gain) > 1e-12:
            for i in group:
                ff[i] = -tau_e / gain
        self.a0 = [min(c0 + max(f, 0.0), 1.0) for f in ff]

    # --- one period ---------------------------------------------------------------------------
    def step(self, position, velocity) -> tuple[float, float, float]:
        """Force of the hand on the handle at this step (the arm then moves one period)."""
        T = self.period
        self.t += T
        if self.intention.moving:
            self._set_reference(self.intention.at(self.t))
        q1, q2, w1, w2 = self.q1, self.q2, self.w1, self.w2
        s1, c1 = math.sin(q1), math.cos(q1)
        s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
        j11, j12 = -L1 * s1 - L2 * s12, -L2 * s12
        j21, j22 = L1 * c1 + L2 * c12, L2 * c12
        hx, hy = L1 * c1 + L2 * c12, L1 * s1 + L2 * s12
        vx, vy = j11 * w1 + j12 * w2, j21 * w1 + j22 * w2
        kg, bg = self.k_grip, self.b_grip
        fx = kg * (hx - self.hand_ref[0] - position[0]) + bg * (vx - velocity[0])
        fy = kg * (hy - self.hand_ref[1] - position[1]) + bg * (vy - velocity[1])
        fz = kg * (self.z - position[2]) + bg * (self.vz - velocity[2])
        # muscles: stretch signal now, reflex from δ ago
        d1, d2, l0, mu = q1 - self.q_ref[0], q2 - self.q_ref[1], self.l_ref, self.mu
        buf = self._buf
        now = []
        tau_s = tau_e = 0.0
        act, a0, lam, G = self.act, self.a0, self.lam, self.gain
        ga, gd, bp = self.g_act, self.g_deact, self.damping
        delayed = buf[self._i] if buf else None
        for i, (fmax, rs, re, ks, ke, vn) in enumerate(self._mus):
            l = l0 - ks * d1 - ke * d2
            dl = -(ks * w1 + ke * w2)
            s = l + mu * dl
            now.append(s)
            u = a0[i] * (1.0 + G * ((delayed[i] if delayed else s) - lam[i]))
            u = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)
            a = act[i]
            a += (u - a) * (ga if u > a else gd)
            act[i] = a
            v = dl * vn
            f = fmax * (a * force_length(l) * force_velocity(v) + passive_elastic(l) + bp * v)
            tau_s += rs * f
            tau_e += re * f
        if buf:
            buf[self._i] = tuple(now)
            self._i = (self._i + 1) % len(buf)
        # the grip's reaction on the hand: −F_g
        tau_s -= j11 * fx + j21 * fy
        tau_e -= j12 * fx + j22 * fy
        cq = math.cos(q2)
        m11 = I1 + I2 + M1 * C1 * C1 + M2 * (L1 * L1 + C2 * C2 + 2.0 * L1 * C2 * cq)
        m12 = I2 + M2 * (C2 * C2 + L1 * C2 * cq)
        m22 = I2 + M2 * C2 * C2
        h = M2 * L1 * C2 * math.sin(q2)
        r1 = tau_s + h * (2.0 * w1 * w2 + w2 * w2)
        r2 = tau_e - h * w1 * w1
        det = m11 * m22 - m12 * m12
        w1 += T * (m22 * r1 - m12 * r2) / det
        w2 += T * (m11 * r2 - m12 * r1) / det
        self.w1, self.w2 = w1, w2
        self.q1, self.q2 = q1 + T * w1, q2 + T * w2
        # out of plane: mass-spring-damper hand
        az = (-self.kz * (self.z - self.z_target) - self.bz * self.vz - fz) / self.mz
        self.vz += T * az
        self.z += T * self.vz
        self.force = (fx, fy, fz)
        return self.force

    @property
    def hand(self) -> tuple[float, float, float]:
        """Hand position (device frame)."""
        x, y = forward(self.q1, self.q2)
        return (x - self.hand_ref[0], y - self.hand_ref[1], self.z)

    @property
    def activation(self) -> list[float]:
        return list(self.act)
