"""Hill-type muscle-tendon unit (seed 003), rigid tendon. Pure, scalar.

Normalised fibre length l̃ = l_f/l_opt, fibre velocity ṽ = l̇_f/v_max (> 0 lengthening),
v_max = 10·l_opt/s, l_f = (l_mt − l_ts)/cos α₀ (rigid tendon, constant pennation α₀).
    activation   ȧ = (u − a)/τ(u),  τ = τ_act (10 ms) if u > a else τ_deact (40 ms)
    force–length f_L(l̃) = 1 − ((l̃ − 1)/0.5)²  (≥ 0)
    force–velocity, shortening (Hill):  f_V = (1 + ṽ)/(1 − ṽ/A),  A = 0.25, f_V(−1) = 0
                    lengthening:        f_V = (N·ṽ + c)/(ṽ + c),  N = 1.8, c = (N − 1)/(2(1 + 1/A))
                    (plateau N, slope at ṽ = 0 twice the shortening one)
    passive elastic f_PE(l̃) = (exp(k_PE(l̃ − 1)/ε₀) − 1)/(exp(k_PE) − 1) for l̃ > 1, k_PE 4,
                    ε₀ 0.6 (Thelen 2003)
    F = F_max·(a·f_L·f_V + f_PE + b_p·ṽ)      (b_p: passive fibre damping, F_visc)
Muscle values (``ARM26``): OpenSim's Arm26 model (arm26.osim; values as in its bioMod
conversion, pyomeca/cocofest examples/msk_models/Arm26/arm26.bioMod): F_max, l_opt, l_ts,
α₀; τ_act/τ_deact: Arm26's Thelen2003Muscle. The moment arms are constant and chosen, not
taken from Arm26's paths: magnitudes of the order reported for the elbow (biceps ≈ 3.5 cm,
brachialis and triceps ≈ 2–3 cm), sized so that flexors and extensors give equal torque
per joint at equal activation (Σ r·F_max = 0 at shoulder and at elbow).
"""

from __future__ import annotations

import math
from typing import NamedTuple

TAU_ACT = 0.010      # s
TAU_DEACT = 0.040    # s
V_MAX = 10.0         # l_opt/s
HILL_A = 0.25
ECC_PLATEAU = 1.8
_ECC_C = (ECC_PLATEAU - 1.0) / (2.0 * (1.0 + 1.0 / HILL_A))
_KPE, _EPS0 = 4.0, 0.6
_PE_NORM = 1.0 / (math.exp(_KPE) - 1.0)


class Muscle(NamedTuple):
    name: str
    f_max: float         # N
    l_opt: float         # m
    l_slack: float       # tendon slack length, m
    pennation: float     # α₀, rad
    r_shoulder: float    # moment arm, m (> 0: flexor; flexion = +q)
    r_elbow: float


# Arm26 (see the module docstring); flexion: shoulder horizontal flexion, elbow flexion
ARM26 = (
    Muscle('TRIlong', 798.52, 0.134, 0.143, 0.20944, -0.033, -0.0278),
    Muscle('BIClong', 624.3, 0.1157, 0.2723, 0.0, 0.025, 0.035),
    Muscle('BICshort', 435.56, 0.1321, 0.1923, 0.0, 0.025, 0.035),
    Muscle('TRIlat', 624.3, 0.1138, 0.098, 0.15708, 0.0, -0.0278),
    Muscle('TRImed', 624.3, 0.1138, 0.0908, 0.15708, 0.0, -0.0278),
    Muscle('BRA', 987.26, 0.0858, 0.0535, 0.0, 0.0, 0.02),
)


def force_length(l: float) -> float:
    """f_L(l̃)."""
    x = (l - 1.0) * 2.0
    return 1.0 - x * x if -1.0 < x < 1.0 else 0.0


def force_velocity(v: float) -> float:
    """f_V(ṽ), ṽ in v_max (> 0 lengthening)."""
    if v <= 0.0:
        return (1.0 + v) / (1.0 - v / HILL_A) if v > -1.0 else 0.0
    return (ECC_PLATEAU * v + _ECC_C) / (v + _ECC_C)


def passive_elastic(l: float) -> float:
    """f_PE(l̃), 0 at and below l_opt."""
    return (math.exp(_KPE * (l - 1.0) / _EPS0) - 1.0) * _PE_NORM if l > 1.0 else 0.0


def activation_factors(period: float) -> tuple[float, float]:
    """Exact per-step factors of ȧ = (u − a)/τ: a += (u − a)·g, g = 1 − exp(−T/τ),
    for τ_act and τ_deact."""
    return 1.0 - math.exp(-period / TAU_ACT), 1.0 - math.exp(-period / TAU_DEACT)


def muscle_force(m: Muscle, a: float, l: float, v: float, damping: float) -> float:
    """F = F_max·(a·f_L·f_V + f_PE + b_p·ṽ) (tension ≥ 0 except the damping term)."""
    return m.f_max * (a * force_length(l) * force_velocity(v) + passive_elastic(l) + damping * v)
