"""Endpoint impedance of an operator from a small perturbation. Pure.

The handle is moved (position source) by a multi-sine d(t) = Σ A·sin(2πf_k t + φ_k) along one
axis about where the hand holds it; the force the hand exerts on the handle is fitted by
least squares, after a settling time, as
    F(t) = −(M·d̈ + B·ḋ + K·d) + F₀
(M, B, K: the endpoint impedance seen at the handle, grip included; r²: the share of the
force's variance the fit explains).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

FREQUENCIES = (0.7, 1.3, 2.1, 3.1, 4.3, 5.3)     # Hz


class Impedance(NamedTuple):
    mass: float         # kg
    damping: float      # N·s/m
    stiffness: float    # N/m
    r2: float


def fit_endpoint_impedance(operator, axis: int = 0, amplitude: float = 1.5e-3,
                           frequencies=FREQUENCIES, settle: float = 1.0, duration: float = 3.0,
                           seed: int = 0) -> Impedance:
    """Perturb a fresh ``operator`` (``step(position, velocity)`` → force on the handle,
    ``period``) along ``axis`` with a multi-sine of total amplitude ``amplitude`` (m,
    random phases from ``seed``) and fit M, B, K on the last ``duration`` s."""
    T = operator.period
    n = int(round((settle + duration) / T))
    t = np.arange(n) * T
    w = 2 * np.pi * np.asarray(frequencies, float)
    phase = np.random.default_rng(seed).uniform(0, 2 * np.pi, len(w))
    a = amplitude / len(w)
    arg = np.outer(t, w) + phase
    d = a * np.sin(arg).sum(axis=1)
    v = a * (w * np.cos(arg)).sum(axis=1)
    acc = -a * (w * w * np.sin(arg)).sum(axis=1)
    x0 = operator.hand
    force = np.empty(n)
    pos, vel = list(x0), [0.0, 0.0, 0.0]
    for k in range(n):
        pos[axis], vel[axis] = x0[axis] + d[k], v[k]
        force[k] = operator.step(pos, vel)[axis]
    s = slice(int(round(settle / T)), n)
    X = np.column_stack([acc[s], v[s], d[s], np.ones(n - s.start)])
    theta, *_ = np.linalg.lstsq(X, -force[s], rcond=None)
    res = -force[s] - X @ theta
    r2 = 1.0 - float(np.var(res) / np.var(force[s]))
    return Impedance(float(theta[0]), float(theta[1]), float(theta[2]), r2)
