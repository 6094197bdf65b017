"""Joint impedance control of the servicer arm: τ = K(q_d − q) − D(q)·q̇, torque-limited.

Pure module (numpy). The LWR4+'s joint impedance mode (stiffness K, damping ratio ζ)
without its gravity and friction terms (none in orbit); the same controller the facility
run will use. D(q) by double diagonalisation of the arm's mass matrix M(q) and K (the DLR
light-weight-arm design, Albu-Schäffer et al. 2003): with M = L·Lᵀ (Cholesky) and
L⁻¹·K·L⁻ᵀ = V·Λ·Vᵀ, D = L·V·diag(2ζ√λ_i)·Vᵀ·Lᵀ, so every mode of M·q̈ + D·q̇ + K·q = 0
has the damping ratio ζ. A diagonal D_i = 2ζ√(K_i·M_ii) is not enough: near q₂ = 0 the
axes of J1 and J3 line up and the mode q̇₁ = −q̇₃ has ~0.01 kg·m² of inertia, so
D·T/I > 2 and the sampled (1 kHz) damper goes unstable. Saturation |τ_i| ≤ τ_max,i from
``LwrDescription.torque_limit``; the unclipped demand is kept so a run can report how often
the limits bit. The gripper fingers: a PD on the half-opening with the gripper's force
limit. Gains and figures: docs/servicer.md#impedance-control
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from oossim_ros.blocks.servicer.lwr_description import LwrDescription

STIFFNESS = (1000.0, 1000.0, 600.0, 600.0, 200.0, 100.0, 50.0)      # N·m/rad


def modal_damping(mass_matrix: np.ndarray, stiffness: np.ndarray, ratio: float) -> np.ndarray:
    """D with damping ratio ``ratio`` in every mode of (M, K), K diagonal (as a vector)."""
    chol = np.linalg.cholesky(mass_matrix)
    inv = np.linalg.inv(chol)
    lam, vec = np.linalg.eigh(inv @ (stiffness[:, None] * inv.T))
    b = chol @ vec
    return (b * (2.0 * ratio * np.sqrt(np.maximum(lam, 0.0)))) @ b.T


@dataclass
class JointImpedance:
    """τ = clip(K(q_d − q) − D(q)·(q̇ − q̇_d), ±τ_max), D = ``modal_damping(M(q), K, ζ)``."""

    stiffness: np.ndarray = field(default_factory=lambda: np.array(STIFFNESS))
    damping_ratio: float = 0.7
    torque_limit: np.ndarray = field(default_factory=lambda: LwrDescription().torque_limit)
    demand: np.ndarray = field(default_factory=lambda: np.zeros(7))   # last, unclipped

    def __post_init__(self):
        self.stiffness = np.asarray(self.stiffness, float)
        self.torque_limit = np.asarray(self.torque_limit, float)

    def damping(self, mass_matrix: np.ndarray) -> np.ndarray:
        return modal_damping(mass_matrix, self.stiffness, self.damping_ratio)

    def torque(self, q, dq, q_desired, mass_matrix, dq_desired=None) -> np.ndarray:
        e_dot = np.asarray(dq, float) if dq_desired is None else dq - dq_desired
        return self.limit(self.stiffness * (q_desired - q) - self.damping(mass_matrix) @ e_dot)

    def limit(self, demand) -> np.ndarray:
        """Clip a torque demand to ±τ_max (kept as ``demand``)."""
        self.demand = np.asarray(demand, float)
        return np.clip(self.demand, -self.torque_limit, self.torque_limit)

    @property
    def saturated(self) -> bool:
        return bool(np.any(np.abs(self.demand) > self.torque_limit))


@dataclass
class FingerServo:
    """Both fingers: f = clip(k(s_d − s) − d·ṡ, ±f_max), s the half-opening (m)."""

    stiffness: float = 500.0         # N/m (0.1 kg finger: ~11 Hz)
    damping: float = 10.0            # N·s/m
    force_limit: float = LwrDescription().gripper.force

    def force(self, s, ds, s_desired) -> np.ndarray:
        f = self.stiffness * (s_desired - np.asarray(s, float)) - self.damping * np.asarray(ds)
        return np.clip(f, -self.force_limit, self.force_limit)
