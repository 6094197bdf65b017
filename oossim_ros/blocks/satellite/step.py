"""satellite_dynamics' step: contact wrench -> twist v1, pose and energies of the
free-floating satellite (admittance)."""

from __future__ import annotations

import numpy as np

from oossim_ros.blocks.satellite.rigid_body import RigidBody
from oossim_ros.wire import topics as t


class SatelliteStep:
    def __init__(self, p: dict, counters: dict):
        self.p, self.counters = p, counters
        self.body = RigidBody(p['mass'], np.reshape(p['inertia'], (3, 3)),
                              p['initial_position'], p['initial_orientation'], p['initial_twist'],
                              integrator=p['integrator'])
        self.wrench = t.DELAY_WRENCH if p['measurement_path'] else t.FT_WRENCH

    def step(self, k: int, v: dict) -> dict:
        b = self.body
        b.step(v[self.wrench.name], self.p['control_period'])
        s = b.state
        self.counters['guarded_corrections'] = b.guarded
        return {t.SAT_TWIST: b.twist_world(),
                t.SAT_POSE: t.pose_fields(s.position, s.orientation),
                t.SAT_RECORD: [b.kinetic_energy(), b.observed_energy, b.dissipated_energy,
                               float(b.beta[0]), float(b.beta[1])]}
