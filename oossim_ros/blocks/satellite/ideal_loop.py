"""Ideal-plant loops of the satellite integrators (no robot, no delay): the reference
experiments of the energy tables and tests. Pure."""

from __future__ import annotations

import numpy as np

from oossim_ros.blocks.satellite.rigid_body import RigidBody


def contact_run(integrator: str, T: float, k_wall: float, duration: float = 30.0,
                twist=(0.05, 0, 0, 0, 0, 0)):
    """100 kg body between two spring walls (x = ±0.1 m), ideal plant: F(k) measured at
    x(k), v(k+1) rendered, x(k+1) = x(k) + T·v(k+1). Returns (KE after / KE before per
    contact, min observed energy, body)."""
    m = 100.0
    b = RigidBody(m, np.eye(3), [0, 0, 0], [1, 0, 0, 0], twist, integrator=integrator)
    ratios, before, inside, min_obs = [], 0.0, False, np.inf
    for _ in range(int(round(duration / T))):
        x = b.state.position[0]
        f = -k_wall * (x - 0.1) if x > 0.1 else (-k_wall * (x + 0.1) if x < -0.1 else 0.0)
        touching = f != 0.0
        if touching and not inside:
            before = b.kinetic_energy()          # motion that brought it to the wall
        b.step(np.array([f, 0, 0, 0, 0, 0]), T)
        if inside and not touching:
            ratios.append(b.kinetic_energy() / before)   # first free-flight motion
        inside = touching
        min_obs = min(min_obs, b.observed_energy)
    return np.array(ratios), min_obs, b


def tumbler_run(integrator: str, T: float = 0.01, duration: float = 60.0):
    b = RigidBody(1.0, np.diag([1.0, 2.0, 3.0]), [0, 0, 0], [1, 0, 0, 0],
                  [0, 0, 0, 0.01, 1.0, 0.01], integrator=integrator)
    h0, l0 = b.kinetic_energy(), b.angular_momentum_world()
    h, l_err, obs = [], [], []
    for _ in range(int(round(duration / T))):
        b.step(np.zeros(6), T)
        h.append(b.kinetic_energy() / h0 - 1.0)
        l_err.append(np.linalg.norm(b.angular_momentum_world() - l0))
        obs.append(b.observed_energy)
    return np.array(h), np.array(l_err), np.array(obs), np.linalg.norm(l0)
