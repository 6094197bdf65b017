"""satellite_dynamics' step: contact wrench -> twist v1, pose and energies of the
free-floating satellite (admittance)."""

from __future__ import annotations

import numpy as np

from oossim_ros.blocks.satellite.rigid_body import RigidBody
from oossim_ros.wire import topics as t


class SatelliteStep:
    def __init__(self, p: dict):
        self.p = p
        self.body = RigidBody(p['mass'], np.reshape(p['inertia'], (3, 3)),
                              p['initial_position'], p['initial_orientation'], p['initial_twist'],
                              integrator=p['integrator'])
        self.wrench = (t.DELAY_WRENCH if p['measurement_path'] else t.FT_WRENCH).name
        self.period = p['control_period']

    def counters(self) -> dict[str, int]:
        return {'guarded_corrections': self.body.guarded}

    def step(self, k: int, v: dict) -> dict:
        b = self.body
        b.step(v[self.wrench], self.period)
        position, (w, x, y, z) = b.pose_floats()
        return {t.SAT_TWIST: b.twist_list(), t.SAT_POSE: [*position, x, y, z, w],
                t.SAT_RECORD: [b.kinetic_energy(), b.observed_energy, b.dissipated_energy,
                               *b.beta_floats()]}
