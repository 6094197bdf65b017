"""tdpa's step: passivity observer and controller on the delay two-port -> command v2;
the channel observer also watches the mock-up's measured COM twist."""

from __future__ import annotations

import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.passivity.controller import PassivityController
from oossim_ros.blocks.twist_transport import sensor_to_com
from oossim_ros.wire import topics as t


class TdpaStep:
    def __init__(self, p: dict, counters: dict):
        self.p, self.counters = p, counters
        self.pc = PassivityController(p['control_period'], p['pc_mode'], p['beta_max'],
                                      p['force_epsilon'], p['observer'], p['plant_lag_periods'],
                                      p['correction_rate'], p['channel_force_min'],
                                      p['correction_angular_rate'])
        self.com = np.asarray(p['mockup_com'], float)

    def set_mode(self, mode: str) -> float:
        """A bumpless pc_mode switch (fading over switch_fade); returns the written-off J."""
        fade = int(round(self.p['switch_fade'] / self.p['control_period']))
        return self.pc.set_mode(mode, fade)

    def step(self, k: int, v: dict) -> dict:
        R = rotation.to_matrix(rotation.normalize(v[t.TCP_POSE.name]))
        measured = sensor_to_com(v[t.TCP_TWIST.name], R @ self.com)
        out = self.pc.step(v[t.FT_WRENCH.name], v[t.SAT_TWIST.name], v[t.DELAY_TWIST.name],
                           measured)
        self.counters['beta_saturations'] = self.pc.saturations
        return {t.TDPA_TWIST: out.command,
                t.TDPA_RECORD: [out.observed, out.dissipated, out.passivity, out.channel,
                                out.plant, *out.beta.tolist()]}
