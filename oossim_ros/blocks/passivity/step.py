"""tdpa's step: passivity observer and controller on the delay two-port -> command v2;
the channel observer also watches the mock-up's measured COM twist."""

from __future__ import annotations

from oossim_ros.blocks import vec3
from oossim_ros.blocks.passivity.controller import PassivityController
from oossim_ros.blocks.twist_transport import sensor_to_com
from oossim_ros.config.blocks import PassivityConfig
from oossim_ros.wire import topics as t


class TdpaStep:
    def __init__(self, p: dict):
        self.p = p
        self.pc = PassivityController(PassivityConfig.from_node(p))
        self.com = tuple(float(x) for x in p['mockup_com'])

    def counters(self) -> dict[str, int]:
        return {'beta_saturations': self.pc.saturations}

    def set_mode(self, mode: str) -> float:
        """A bumpless pc_mode switch (fading over switch_fade); returns the written-off J."""
        fade = int(round(self.p['switch_fade'] / self.p['control_period']))
        return self.pc.set_mode(mode, fade)

    def step(self, k: int, v: dict) -> dict:
        R = vec3.quat_matrix(vec3.unit_quat(v[t.TCP_POSE.name]))
        measured = sensor_to_com(v[t.TCP_TWIST.name], vec3.mat_vec(R, self.com))
        out = self.pc.step(v[t.FT_WRENCH.name], v[t.SAT_TWIST.name], v[t.DELAY_TWIST.name],
                           measured)
        return {t.TDPA_TWIST: out.command_floats,
                t.TDPA_RECORD: [out.observed, out.dissipated, out.passivity, out.channel,
                                out.plant, *out.beta_floats]}
