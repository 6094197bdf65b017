"""Time-domain passivity approach (TDPA) for the delay two-port. Pure.

Sign convention: F(k) is the contact wrench acting ON the mock-up (what the FT node
publishes), v1(k) the satellite's twist, v1d(k) = v1(k−µ) the delayed twist, v2(k)
the command sent to the robot. Over a sample the environment does work T·F·v2 on the
rendered body while the simulated satellite is credited T·F·v1, so the two-port
(delay + controller) absorbs
    ΔE(k) = T·F(k)ᵀ(v2(k) − v1(k)).
Split v2 = v1d + Δv: the delay alone contributes the observed flow
    W(k) = Σ T·F(k)ᵀ(v1d(k) − v1(k))       (passivity observer)
and the controller Δv = β·F contributes E_d(k) = Σ T·β(k)·‖F(k)‖² ≥ 0 (dissipated).
The loop is passive while W + E_d ≥ 0. The standard controller chooses the smallest
scalar β ≥ 0 that restores it each sample:
    β(k) = −(W(k) + E_d(k−1)) / (T·‖F(k)‖²)  if W(k) + E_d(k−1) < 0, else 0,
limited to β_max; v2 = v1d + β·F (the robot yields along the contact force).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PC_MODES = ('off', 'standard')


@dataclass
class PassivityOutput:
    command: np.ndarray      # v2(k)
    beta: np.ndarray         # β per axis (6), equal entries for the scalar controller
    observed: float          # W(k)
    dissipated: float        # E_d(k)
    saturated: bool          # β hit β_max: part of the active energy left pending

    @property
    def passivity(self) -> float:
        """W + E_d: ≥ 0 while the two-port is passive."""
        return self.observed + self.dissipated


class PassivityController:
    def __init__(self, period: float, mode: str = 'standard', beta_max: float = 1.0,
                 force_epsilon: float = 1e-3):
        if mode not in PC_MODES:
            raise ValueError(f'pc_mode must be one of {PC_MODES}, got {mode!r}')
        self.period = period
        self.mode = mode
        self.beta_max = beta_max
        self.force_epsilon = force_epsilon
        self.observed = 0.0
        self.dissipated = 0.0
        self.saturations = 0

    def step(self, wrench: np.ndarray, v1: np.ndarray, v1_delayed: np.ndarray) -> PassivityOutput:
        T = self.period
        self.observed += T * float(wrench @ (v1_delayed - v1))
        beta = 0.0
        saturated = False
        deficit = self.observed + self.dissipated
        norm2 = float(wrench @ wrench)
        if self.mode == 'standard' and deficit < 0 and norm2 > self.force_epsilon ** 2:
            beta = -deficit / (T * norm2)
            if beta > self.beta_max:
                beta, saturated = self.beta_max, True
                self.saturations += 1
            self.dissipated += T * beta * norm2
        command = v1_delayed + beta * wrench
        return PassivityOutput(command, np.full(6, beta), self.observed, self.dissipated,
                               saturated)
