"""One direction of the space link: the project's ``DelayModel`` carrying ``Packet``s. Pure.

Geostationary profile (``SpaceLinkConfig`` defaults): one-way 300 ms ± 50 ms (a bounded random
walk over 10 s: 250–350 ms; the hop is ≥ 239 ms by geometry), 0–20 ms jitter, 1 % loss in
Gilbert–Elliott bursts of mean 5 packets. One packet in and one out per step: the output is
the newest-sequence packet arrived (older arrivals are dropped: reordered), held when
nothing newer came (lost or late), ``packet.EMPTY`` before the first. ``retune`` changes
the delay, variation, jitter and loss at run time (a new mean delay is reached one sample
per step).
"""

from __future__ import annotations

from oossim_ros.blocks.delay.delay_line import DelayModel
from oossim_ros.blocks.telepresence.packet import Packet
from oossim_ros.config.blocks import SpaceLinkConfig


class SpaceLink:
    def __init__(self, config: SpaceLinkConfig):
        self.model = DelayModel(config)

    @property
    def config(self) -> SpaceLinkConfig:
        return self.model.config

    def push(self, packet: Packet) -> Packet:
        """Send this step's packet; the packet the receiver holds at this step."""
        return Packet(*self.model.push(packet))

    def retune(self, **values: float) -> None:
        """New delay_ms, variation_ms, jitter_ms, loss_probability, loss_burst_length (any
        of them; ParameterError, nothing changed, if the config refuses them)."""
        c, T = self.model.config, self.model.config.control_period
        unknown = set(values) - {'delay_ms', 'variation_ms', 'jitter_ms', 'loss_probability',
                                 'loss_burst_length'}
        if unknown:
            raise ValueError(f'cannot retune {sorted(unknown)}')
        new = {k: values.get(k, getattr(c, k)) for k in
               ('delay_ms', 'variation_ms', 'jitter_ms', 'loss_probability', 'loss_burst_length')}
        self.model.retune(round(new['delay_ms'] * 1e-3 / T), round(new['variation_ms'] * 1e-3 / T),
                          round(new['jitter_ms'] * 1e-3 / T), new['loss_probability'],
                          new['loss_burst_length'])

    @property
    def stats(self) -> dict:
        m = self.model
        return {'steps': m.steps, 'lost': m.lost, 'reordered': m.reordered, 'held': m.held,
                'last_delay': m.last_delay}
