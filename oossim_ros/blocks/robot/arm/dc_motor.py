"""Joint actuators: permanent-magnet DC motors + gearbox, PD on the armature voltage. Pure numpy.

Per joint, motor side ω_m = N·q̇ (gear ratio N, efficiency η, friction b, f_c, v_c):
    L·di/dt + R·i + Ke·ω_m = V,   τ_joint = η·N·Kt·i − b·q̇ − f_c·tanh(q̇/v_c)
drive, per physics substep: V = Ke·N·q̇_d + Kp·(q_d − q) + Kd·(q̇_d − q̇) + V_ff,
|V| ≤ V_max, |i| ≤ I_max. ``advance``: exact electrical update over the substep, returns
the mean joint torque; ``design_gains``: Kp, Kd from pole placement of the
voltage-controlled loop (J incl. the armature N²·J_m).
Model, current limit and gain design: docs/physics.md#dc-motor-servos
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

SPEED_MARGIN = 1.15        # default no-load speed / rated max joint speed


@dataclass(frozen=True)
class MotorParams:
    """Per-joint motor + gearbox parameters, each an (n,) array (SI units; joint side for
    friction)."""

    gear_ratio: np.ndarray          # N
    torque_constant: np.ndarray     # Kt, N·m/A
    emf_constant: np.ndarray        # Ke, V·s/rad
    resistance: np.ndarray          # R, Ω
    inductance: np.ndarray          # L, H
    rotor_inertia: np.ndarray       # J_m, kg·m² (motor side, incl. brake/encoder)
    voltage_max: np.ndarray         # V
    current_max: np.ndarray         # A
    efficiency: np.ndarray          # η of the gearbox
    viscous: np.ndarray             # b, N·m·s/rad at the joint
    coulomb: np.ndarray             # f_c, N·m at the joint
    coulomb_velocity: np.ndarray    # v_c, rad/s (tanh smoothing)

    def __post_init__(self):
        n = None
        for f in fields(self):
            v = np.array(getattr(self, f.name), dtype=float).reshape(-1)
            if n is None:
                n = v.size
            if v.size == 1 and n > 1:
                v = np.full(n, v[0])
            if v.size != n or not np.all(np.isfinite(v)):
                raise ValueError(f'motor parameter {f.name}={getattr(self, f.name)!r} must be '
                                 f'{n} finite numbers')
            positive = f.name not in ('viscous', 'coulomb', 'inductance')
            if np.any(v <= 0) if positive else np.any(v < 0):
                raise ValueError(f'motor parameter {f.name}={v.tolist()} must be '
                                 f'{"> 0" if positive else ">= 0"}')
            if f.name == 'efficiency' and np.any(v > 1):
                raise ValueError(f'motor parameter efficiency={v.tolist()} must be in (0, 1]')
            v.flags.writeable = False
            object.__setattr__(self, f.name, v)

    @property
    def n(self) -> int:
        return int(self.gear_ratio.size)

    def with_(self, **changes: Any) -> 'MotorParams':
        return replace(self, **changes)

    # --- derived figures (joint side) ----------------------------------------------------
    @property
    def armature(self) -> np.ndarray:
        """Reflected rotor inertia N²·J_m, kg·m²."""
        return self.gear_ratio ** 2 * self.rotor_inertia

    @property
    def torque_gain(self) -> np.ndarray:
        """Joint torque per ampere η·N·Kt, N·m/A."""
        return self.efficiency * self.gear_ratio * self.torque_constant

    @property
    def no_load_speed(self) -> np.ndarray:
        """V_max/(Ke·N), rad/s: the fastest the motor can turn the joint unloaded."""
        return self.voltage_max / (self.emf_constant * self.gear_ratio)

    @property
    def peak_torque(self) -> np.ndarray:
        """η·N·Kt·I_max, N·m."""
        return self.torque_gain * self.current_max

    @property
    def electrical_time_constant(self) -> np.ndarray:
        return self.inductance / self.resistance

    @property
    def back_emf_damping(self) -> np.ndarray:
        """η·Kt·Ke·N²/R, N·m·s/rad: the short-circuit damping of the motor at the joint."""
        return self.torque_gain * self.emf_constant * self.gear_ratio / self.resistance


def kr120_motor_params(max_joint_speed, voltage_max: float = 560.0,
                       margin: float = SPEED_MARGIN) -> MotorParams:
    """Plausible KR-120-class drives. Ke = V_max/(margin·N·q̇_max), so the no-load speed is
    ``margin`` × the rated joint speed; Kt = Ke (SI). Main axes: ~5–7 kW servo motors
    (peak 40–60 A on a 560 V DC link), wrist: ~2–3 kW. τ_e = L/R = 2 ms (main), 1.5 ms
    (wrist)."""
    qd = np.asarray(max_joint_speed, float)
    n = np.array([220.0, 230.0, 200.0, 100.0, 110.0, 100.0])
    ke = voltage_max / (margin * n * qd)
    r = np.array([0.35, 0.30, 0.40, 0.90, 0.90, 1.20])
    tau_e = np.array([2e-3, 2e-3, 2e-3, 1.5e-3, 1.5e-3, 1.5e-3])
    return MotorParams(
        gear_ratio=n, torque_constant=ke, emf_constant=ke, resistance=r,
        inductance=r * tau_e, rotor_inertia=np.array([3.5e-3, 4.5e-3, 3.0e-3, 1.2e-3, 1.2e-3,
                                                      0.8e-3]),
        voltage_max=np.full(6, voltage_max), current_max=np.array([45.0, 60, 40, 20, 20, 15]),
        efficiency=np.full(6, 0.9), viscous=np.array([60.0, 80, 50, 10, 10, 5]),
        coulomb=np.array([80.0, 100, 70, 20, 20, 12]), coulomb_velocity=np.full(6, 5e-3))


def design_gains(p: MotorParams, inertia, bandwidth_hz, damping=0.8) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    """(Kp [V/rad], Kd [V·s/rad]) placing the joint poles at ω = 2π·bandwidth, ζ = damping
    and p₃ = 1/τ_e − 2ζω (see the module docstring); ValueError if p₃ < ω."""
    j = np.asarray(inertia, float)
    w = 2 * math.pi * np.broadcast_to(np.asarray(bandwidth_hz, float), j.shape)
    z = np.broadcast_to(np.asarray(damping, float), j.shape)
    tau = p.electrical_time_constant
    if np.any(tau <= 0):
        raise ValueError('design_gains needs inductance > 0 (pole sum 1/τ_e)')
    p3 = 1.0 / tau - 2 * z * w
    if np.any(p3 < w):
        raise ValueError(f'servo bandwidth {np.asarray(bandwidth_hz).tolist()} Hz too high for '
                         f'the electrical time constants {tau.tolist()} s (third pole '
                         f'{p3.tolist()} 1/s would be slower than ω)')
    a = p.torque_gain / p.resistance
    kp = p3 * w * w * tau * j / a
    kd = (2 * z * w * p3 + w * w) * tau * j / a - p.emf_constant * p.gear_ratio
    return kp, kd


class DCMotorBank:
    """n DC-motor joint drives with a PD voltage law; the electrical state is the current.

    ``drive`` is one physics substep (the law, then the electrical update) in scalar
    form, per joint on Python floats: the per-step path. ``command_voltage`` and
    ``advance`` are the same math on arrays, one stage each."""

    def __init__(self, params: MotorParams, kp, kd):
        self.p = params
        n = self.n = params.n
        self._i = [0.0] * n              # armature current per joint, A
        self._v = [0.0] * n              # last commanded voltage (after the voltage limit)
        self.current_limited = np.zeros(n, bool)
        self.voltage_limited = np.zeros(n, bool)
        self.saturation_counts = {'voltage': 0, 'current': 0}   # substeps with any joint at it
        p = params
        self._ke_n = (p.emf_constant * p.gear_ratio).tolist()      # Ke·N: back-EMF per q̇
        self._inv_r = (1.0 / p.resistance).tolist()
        self._r = p.resistance.tolist()
        self._gain = p.torque_gain.tolist()                        # η·N·Kt
        self._vmax, self._imax = p.voltage_max.tolist(), p.current_max.tolist()
        self._tau_e = p.electrical_time_constant.tolist()
        self._visc, self._coul = p.viscous.tolist(), p.coulomb.tolist()
        self._inv_vc = (1.0 / p.coulomb_velocity).tolist()
        self._decay: dict[float, tuple[list[float], list[float]]] = {}
        self.set_gains(kp, kd)

    def set_gains(self, kp, kd) -> None:
        """Kp [V/rad], Kd [V·s/rad] per joint (scalars broadcast)."""
        n = self.n
        self.kp = np.array(np.broadcast_to(np.asarray(kp, float), (n,)))
        self.kd = np.array(np.broadcast_to(np.asarray(kd, float), (n,)))
        self._kp, self._kd = self.kp.tolist(), self.kd.tolist()

    def _floats(self, value) -> list[float]:
        return np.broadcast_to(np.asarray(value, float), (self.n,)).tolist()

    current = property(lambda self: np.array(self._i),
                       lambda self, value: setattr(self, '_i', self._floats(value)),
                       doc='armature current per joint, A')
    voltage = property(lambda self: np.array(self._v),
                       lambda self, value: setattr(self, '_v', self._floats(value)),
                       doc='last commanded voltage per joint (after the voltage limit), V')

    # --- control law ---------------------------------------------------------------------
    def command_voltage(self, q_d, qd_d, q, qd, v_ff=0.0) -> np.ndarray:
        p = self.p
        v = (p.emf_constant * p.gear_ratio * qd_d + self.kp * (q_d - q)
             + self.kd * (qd_d - qd) + v_ff)
        self.voltage_limited = np.abs(v) > p.voltage_max
        if self.voltage_limited.any():
            self.saturation_counts['voltage'] += 1
        self.voltage = np.clip(v, -p.voltage_max, p.voltage_max)
        return self.voltage

    def friction(self, qd) -> np.ndarray:
        p = self.p
        return p.viscous * qd + p.coulomb * np.tanh(qd / p.coulomb_velocity)

    def friction_list(self, qd) -> list[float]:
        """``friction`` of a sequence of joint speeds, as floats."""
        return [b * w + c * math.tanh(w * s)
                for b, c, s, w in zip(self._visc, self._coul, self._inv_vc, qd)]

    def joint_torque(self, qd) -> np.ndarray:
        """Instantaneous joint torque from the present current and joint speed."""
        return np.array(self.joint_torque_list(np.asarray(qd, float).tolist()))

    def joint_torque_list(self, qd) -> list[float]:
        """``joint_torque`` of a sequence of joint speeds, as floats."""
        return [g * i - f for g, i, f in zip(self._gain, self._i, self.friction_list(qd))]

    def holding_voltage(self, tau_joint) -> np.ndarray:
        """R·i of the steady current giving the motor-side joint torque ``tau_joint`` (the
        back-EMF part, Ke·N·q̇, is the law's velocity feed-forward)."""
        p = self.p
        return p.resistance * np.asarray(tau_joint) / p.torque_gain

    def holding_voltage_list(self, tau_joint) -> list[float]:
        return [r * t / g for r, t, g in zip(self._r, tau_joint, self._gain)]

    def set_current_for_torque(self, tau_joint, qd) -> None:
        """Electrical steady state that produces ``tau_joint`` (motor side, before friction
        at speed ``qd``) — used to start a plant without a transient."""
        p = self.p
        i = (np.asarray(tau_joint, float) + self.friction(qd)) / p.torque_gain
        self.current = np.clip(i, -p.current_max, p.current_max)
        self.voltage = np.clip(p.resistance * self.current + p.emf_constant * p.gear_ratio * qd,
                               -p.voltage_max, p.voltage_max)

    # --- electrical integration ----------------------------------------------------------
    def _factors(self, h: float) -> tuple[list[float], list[float]]:
        """Per joint, x = h/τ_e: the decay e^{−x} of the current over h and the mean factor
        (1 − e^{−x})/x (τ_e = 0: 0 and 0, the current jumps to its steady value)."""
        f = self._decay.get(h)
        if f is None:
            decay, frac = [], []
            for tau in self._tau_e:
                if tau > 0:
                    x = h / tau
                    decay.append(math.exp(-x))
                    frac.append(-math.expm1(-x) / x)
                else:
                    decay.append(0.0)
                    frac.append(0.0)
            f = self._decay[h] = (decay, frac)
        return f

    def drive(self, q_d, qd_d, q, qd, v_ff, h: float) -> list[float]:
        """One substep h of every joint: V = Ke·N·q̇_d + Kp·(q_d − q) + Kd·(q̇_d − q̇) + V_ff
        within ±V_max, then the current over h with V and q̇ held (``advance``); returns
        the mean joint torque over h. Sequences of floats in, floats out."""
        decay, frac = self._factors(h)
        volts, torques = self._v, []
        v_lim = i_lim = False
        for j in range(self.n):
            w = qd[j]
            v = (self._ke_n[j] * qd_d[j] + self._kp[j] * (q_d[j] - q[j])
                 + self._kd[j] * (qd_d[j] - w) + v_ff[j])
            vmax = self._vmax[j]
            if v > vmax or v < -vmax:
                v = vmax if v > 0 else -vmax
                v_lim = True
            volts[j] = v
            iss = (v - self._ke_n[j] * w) * self._inv_r[j]       # steady current
            i0 = self._i[j]
            i_end = iss + (i0 - iss) * decay[j]
            i_mean = iss + (i0 - iss) * frac[j]
            if abs(i_end) > self._imax[j]:
                i_lim = True
                i_end, i_mean = self._limited(j, i0, iss, i_end, h)
            self._i[j] = i_end
            torques.append(self._gain[j] * i_mean
                           - (self._visc[j] * w + self._coul[j] * math.tanh(w * self._inv_vc[j])))
        if v_lim:
            self.saturation_counts['voltage'] += 1
        if i_lim:
            self.saturation_counts['current'] += 1
        return torques

    def _limited(self, j: int, i0: float, iss: float, i_free: float, h: float
                 ) -> tuple[float, float]:
        """(end, mean) current of joint j over h when the free response (ending at
        ``i_free``) crosses ±I_max: it follows the response to the limit at t*, then holds."""
        lim = math.copysign(self._imax[j], i_free)
        tau = self._tau_e[j]
        ratio = (lim - iss) / (i0 - iss) if i0 != iss else 0.0
        ts = -tau * math.log(ratio) if tau > 0 and 0 < ratio <= 1 else 0.0
        ts = min(max(ts, 0.0), h)
        part = iss * ts + (i0 - iss) * tau * -math.expm1(-ts / tau) if ts > 0 else 0.0
        return lim, (part + lim * (h - ts)) / h

    def advance(self, voltage, qd, h: float) -> np.ndarray:
        """Integrate the armature current over h with V and ω_m = N·q̇ held; return the mean
        joint torque over h (motor minus friction at ``qd``)."""
        volt = np.broadcast_to(np.asarray(voltage, float), (self.n,)).tolist()
        w = np.broadcast_to(np.asarray(qd, float), (self.n,)).tolist()
        decay, frac = self._factors(h)
        over = np.zeros(self.n, bool)
        mean = []
        for j in range(self.n):
            iss = (volt[j] - self._ke_n[j] * w[j]) * self._inv_r[j]
            i0 = self._i[j]
            i_end = iss + (i0 - iss) * decay[j]
            i_mean = iss + (i0 - iss) * frac[j]
            if abs(i_end) > self._imax[j]:
                over[j] = True
                i_end, i_mean = self._limited(j, i0, iss, i_end, h)
            self._i[j] = i_end
            mean.append(i_mean)
        self.current_limited = over
        if over.any():
            self.saturation_counts['current'] += 1
        return np.array([g * i for g, i in zip(self._gain, mean)]) - self.friction(np.array(w))
