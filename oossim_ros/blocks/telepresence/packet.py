"""The bilateral channel's packet. Pure.

(sequence, send stamp, velocity, force, position, E_in, E_out). The master sends its device's
velocity and position (the twist the slave follows) and the force it displayed; the slave
sends its interaction force (the wrench the master displays), its commanded velocity and
its set-point position. E_in, E_out: the sender's cumulative port energies (J). Sequence
numbers start at 1; 0 is the empty packet a receiver holds before the first arrival. As a
flat tuple of floats it is the delay model's sample as it is.
"""

from __future__ import annotations

from typing import NamedTuple


class Packet(NamedTuple):
    seq: float
    stamp: float         # s, the sender's time of the sample
    vx: float            # velocity, m/s
    vy: float
    vz: float
    fx: float            # force, N
    fy: float
    fz: float
    px: float            # position, m
    py: float
    pz: float
    e_in: float          # J
    e_out: float         # J

    @property
    def velocity(self) -> tuple[float, float, float]:
        return (self.vx, self.vy, self.vz)

    @property
    def force(self) -> tuple[float, float, float]:
        return (self.fx, self.fy, self.fz)

    @property
    def position(self) -> tuple[float, float, float]:
        return (self.px, self.py, self.pz)


EMPTY = Packet(*([0.0] * 13))


def make(seq: int, stamp: float, velocity, force, position, e_in: float,
         e_out: float) -> Packet:
    return Packet(float(seq), stamp, velocity[0], velocity[1], velocity[2], force[0], force[1],
                  force[2], position[0], position[1], position[2], e_in, e_out)
