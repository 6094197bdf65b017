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
    """n DC-motor joint drives with a PD voltage law; the electrical state is the current."""

    def __init__(self, params: MotorParams, kp, kd):
        self.p = params
        n = params.n
        self.kp = np.array(np.broadcast_to(np.asarray(kp, float), (n,)))
        self.kd = np.array(np.broadcast_to(np.asarray(kd, float), (n,)))
        self.current = np.zeros(n)
        self.voltage = np.zeros(n)       # last commanded voltage (after the voltage limit)
        self.current_limited = np.zeros(n, bool)
        self.voltage_limited = np.zeros(n, bool)
        self.saturation_counts = {'voltage': 0, 'current': 0}   # substeps with any joint at it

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

    def joint_torque(self, qd) -> np.ndarray:
        """Instantaneous joint torque from the present current and joint speed."""
        return self.p.torque_gain * self.current - self.friction(qd)

    def holding_voltage(self, tau_joint) -> np.ndarray:
        """R·i of the steady current giving the motor-side joint torque ``tau_joint`` (the
        back-EMF part, Ke·N·q̇, is the law's velocity feed-forward)."""
        p = self.p
        return p.resistance * np.asarray(tau_joint) / p.torque_gain

    def set_current_for_torque(self, tau_joint, qd) -> None:
        """Electrical steady state that produces ``tau_joint`` (motor side, before friction
        at speed ``qd``) — used to start a plant without a transient."""
        p = self.p
        i = (np.asarray(tau_joint, float) + self.friction(qd)) / p.torque_gain
        self.current = np.clip(i, -p.current_max, p.current_max)
        self.voltage = np.clip(p.resistance * self.current + p.emf_constant * p.gear_ratio * qd,
                               -p.voltage_max, p.voltage_max)

    # --- electrical integration ----------------------------------------------------------
    def advance(self, voltage, qd, h: float) -> np.ndarray:
        """Integrate the armature current over h with V and ω_m = N·q̇ held; return the mean
        joint torque over h (motor minus friction at ``qd``)."""
        p = self.p
        i0 = self.current
        iss = (np.asarray(voltage) - p.emf_constant * p.gear_ratio * qd) / p.resistance
        tau_e = p.electrical_time_constant
        with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
            x = np.where(tau_e > 0, h / np.where(tau_e > 0, tau_e, 1.0), np.inf)
            decay = np.exp(-x)
            frac = np.where(np.isfinite(x), -np.expm1(-x) / x, 0.0)   # (1 − e^{−x})/x
        i_end = iss + (i0 - iss) * decay
        i_mean = iss + (i0 - iss) * frac
        imax = p.current_max
        over = np.abs(i_end) > imax
        self.current_limited = over
        if over.any():
            self.saturation_counts['current'] += 1
            lim = np.sign(i_end) * imax
            # time t* at which the free response reaches the limit (i0 is within it)
            with np.errstate(divide='ignore', invalid='ignore'):
                ratio = (lim - iss) / (i0 - iss)
                ts = np.where((tau_e > 0) & (ratio > 0) & (ratio <= 1),
                              -tau_e * np.log(np.where(ratio > 0, ratio, 1.0)), 0.0)
                ts = np.clip(ts, 0.0, h)
                part = np.where(ts > 0, iss * ts + (i0 - iss) * tau_e * -np.expm1(-ts / np.where(
                    tau_e > 0, tau_e, 1.0)), 0.0)
            mean_lim = (part + lim * (h - ts)) / h
            i_mean = np.where(over, mean_lim, i_mean)
            i_end = np.where(over, lim, i_end)
        self.current = i_end
        return p.torque_gain * i_mean - self.friction(qd)

