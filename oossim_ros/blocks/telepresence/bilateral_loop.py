"""The closed telepresence loop in one process, lockstep: operator → haptic device → master
TDPA → space link → slave TDPA → tool point ⇄ environment → space link back. Pure,
deterministic per seed.

Step k (T = control_period):
    F_h = operator(x_m, v_m);  F_m, P_m = master(v_m, x_m, P_s(rx), v_f(F_h), c);
    device(F_h, F_m);  P_m(rx) = forward.push(P_m);  F_s = tool.force();
    v_s, P_s = slave(F_s, P_m(rx), tool.filter(v_m(rx)));  tool(v_s);
    P_s(rx) = backward.push(P_s)                 (the master holds it from step k + 1)
(v_f, c: the device's free velocity and compliance, for the master's exact observer), so
the round trip is d_fw + d_bw + T. ``links(round_trip_ms, ...)`` splits a round trip
into the two one-way configs. ``run`` records every step (``Record``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from oossim_ros.blocks.telepresence import packet as pk
from oossim_ros.blocks.telepresence.bilateral_tdpa import MasterTdpa, SlaveTdpa
from oossim_ros.blocks.telepresence.haptic_device import HapticDevice
from oossim_ros.blocks.telepresence.operator import make_operator
from oossim_ros.blocks.telepresence.slave_tool import ToolPoint
from oossim_ros.blocks.telepresence.space_link import SpaceLink
from oossim_ros.config.blocks import (BilateralTdpaConfig, HapticDeviceConfig, OperatorConfig,
                                      SpaceLinkConfig, ToolConfig)

FIELDS = ('t', 'xm', 'ym', 'zm', 'vxm', 'fxh', 'fxm', 'fym', 'fzm', 'xt', 'yt', 'zt', 'xs',
          'fxs', 'fys', 'fzs', 'fxe', 'w_master', 'w_slave', 'ein_m', 'eout_m', 'ein_s',
          'eout_s', 'alpha', 'beta', 'vdc', 'dx', 'dy', 'dz')
"""Recorded per step: time; device position, x-velocity; hand force x; displayed force (3);
tool position (3), set-point x; reported force F_s (3), contact force x; W and E per side;
α, max β, ‖v_dc‖; the slave's drift p_m(rx) + o − x_s (3)."""


class Record(dict):
    """FIELDS → arrays (one value per step)."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError as exc:
            raise AttributeError(name) from exc


def links(round_trip_ms: float, jitter_ms: float = 0.0, loss_probability: float = 0.0,
          loss_burst_length: float = 0.0, variation_ms: float = 0.0, seed: int = 0,
          control_period: float = 0.001) -> tuple[SpaceLinkConfig, SpaceLinkConfig]:
    """Forward and backward configs: one-way round_trip/2 each (the loop adds T), jitter, loss
    in bursts, a random-walk variation; independent seeds."""
    one_way = 0.5 * round_trip_ms
    common = dict(control_period=control_period, delay_ms=one_way,
                  variation_ms=min(variation_ms, one_way), jitter_ms=jitter_ms,
                  loss_probability=loss_probability, loss_burst_length=loss_burst_length)
    return (SpaceLinkConfig.from_values(common, seed=2 * seed + 1),
            SpaceLinkConfig.from_values(common, seed=2 * seed + 2))


class Event(NamedTuple):
    """At ``time`` (s): any of target (device frame), duration (of the reach),
    co_contraction, pc_mode, environment (kind, wall position, stiffness, damping)."""
    time: float
    changes: dict


class BilateralLoop:
    def __init__(self, operator: OperatorConfig | None = None,
                 device: HapticDeviceConfig | None = None,
                 tdpa: BilateralTdpaConfig | None = None,
                 forward: SpaceLinkConfig | None = None, backward: SpaceLinkConfig | None = None,
                 tool: ToolConfig | None = None):
        self.device = HapticDevice(device or HapticDeviceConfig())
        self.operator = make_operator(operator or OperatorConfig(), self.device.position)
        fw, bw = links(560.0) if forward is None and backward is None else (forward, backward)
        self.forward, self.backward = SpaceLink(fw), SpaceLink(bw)
        tdpa = tdpa or BilateralTdpaConfig()
        self.tool = ToolPoint(tool or ToolConfig())
        self.master = MasterTdpa(tdpa)
        self.slave = SlaveTdpa(tdpa, self.tool.position)
        self.period = self.device.period
        periods = {self.device.period, self.operator.period, self.master.period,
                   self.tool.period, self.forward.config.control_period,
                   self.backward.config.control_period}
        if len(periods) != 1:
            raise ValueError(f'the blocks disagree on control_period: {sorted(periods)}')
        self.received = pk.EMPTY          # the slave's packet as the master holds it
        self.k = 0

    def apply(self, changes: dict) -> None:
        """An Event's changes, at the next step."""
        for key, value in changes.items():
            if key == 'target':
                self.operator.set_target(value, changes.get('duration'))
            elif key == 'co_contraction':
                self.operator.set_co_contraction(value)
            elif key == 'pc_mode':
                self.master.set_mode(value)
                self.slave.set_mode(value)
            elif key == 'environment':
                self.tool.set_environment(*value)
            elif key == 'link':
                self.forward.retune(**value)
                self.backward.retune(**value)
            elif key != 'duration':
                raise ValueError(f'unknown event change {key!r}')

    def step(self) -> tuple:
        dev, tool, master, slave = self.device, self.tool, self.master, self.slave
        x, v = dev.position, dev.velocity
        fh = self.operator.step(x, v)
        fm, tx_m = master.step(v, x, self.received, dev.free_velocity(fh), dev.compliance)
        dev.step(fh, fm)
        rx_m = self.forward.push(tx_m)
        fs = fe = tool.force()
        vs, tx_s = slave.step(fs, rx_m, tool.filter(rx_m.velocity))
        tool.step(vs)
        self.received = self.backward.push(tx_s)
        self.k += 1
        fa, xt, d, vdc = dev.applied, tool.position, slave.drift, slave.correction
        return (self.k * self.period, x[0], x[1], x[2], v[0], fh[0], fa[0], fa[1], fa[2],
                xt[0], xt[1], xt[2], slave.setpoint[0], fs[0], fs[1], fs[2], fe[0],
                master.observed, slave.observed, master.e_in, master.e_out, slave.e_in,
                slave.e_out, master.alpha, max(slave.beta),
                math.sqrt(vdc[0] * vdc[0] + vdc[1] * vdc[1] + vdc[2] * vdc[2]), d[0], d[1], d[2])

    def run(self, duration: float, events=()) -> Record:
        """``duration`` s of steps, ``events`` (Event or (time, changes)) applied on time."""
        pending = sorted((Event(*e) for e in events), key=lambda e: e.time)
        rows = []
        n = int(round(duration / self.period))
        i = 0
        for _ in range(n):
            t = self.k * self.period
            while i < len(pending) and pending[i].time <= t + 1e-12:
                self.apply(pending[i].changes)
                i += 1
            rows.append(self.step())
        data = np.array(rows, float).reshape(-1, len(FIELDS))
        return Record({name: data[:, j] for j, name in enumerate(FIELDS)})


def loop(round_trip_ms: float = 560.0, *, jitter_ms: float = 0.0, loss: float = 0.0,
         burst: float = 0.0, variation_ms: float = 0.0, seed: int = 0, pc_mode: str = 'standard',
         operator: dict | None = None, device: dict | None = None, tdpa: dict | None = None,
         tool: dict | None = None) -> BilateralLoop:
    """A BilateralLoop from plain values (config overrides as dicts)."""
    fw, bw = links(round_trip_ms, jitter_ms, loss, burst, variation_ms, seed)
    return BilateralLoop(OperatorConfig.from_values(operator or {}),
                         HapticDeviceConfig.from_values(device or {}),
                         BilateralTdpaConfig.from_values({'pc_mode': pc_mode, **(tdpa or {})}),
                         fw, bw, ToolConfig.from_values(tool or {}))

