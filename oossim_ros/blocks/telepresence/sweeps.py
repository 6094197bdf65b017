"""Sweeps of the pure loop for the analysis: the push into the wall, its divergence without
the controllers, the delay threshold, the stability map. Pure.

Push: the operator reaches a target ``depth`` behind the wall (x = 0.03 m) in 1 s and holds
it. Diverged: the device's velocity RMS over the run's last third exceeds ``RMS_LIMIT`` (a
settled hold is ≈ 0, a delayed stiff contact without passivity control bounces at
≈ 0.1–1 m/s, bounded only by the device's force limit and workspace).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from oossim_ros.blocks.telepresence.bilateral_loop import Record, loop

RMS_LIMIT = 0.01      # m/s


def push(round_trip_ms: float, *, wall_stiffness: float = 2e4, wall_damping: float | None = None,
         co_contraction: float = 0.03, pc_mode: str = 'standard', duration: float = 6.0,
         depth: float = 0.01, reach: float = 1.0, model: str = 'arm', lag: float | None = None,
         jitter_ms: float = 0.0, loss: float = 0.0, burst: float = 0.0, seed: int = 0) -> Record:
    """The operator pushes ``depth`` m into a wall of ``wall_stiffness`` (damping: ≥ K·T/2,
    2.5·10⁻³·K by default)."""
    tool = {'environment': 'wall', 'wall_stiffness': wall_stiffness,
            'wall_damping': 2.5e-3 * wall_stiffness if wall_damping is None else wall_damping}
    if lag is not None:
        tool['lag'] = lag
    lp = loop(round_trip_ms, jitter_ms=jitter_ms, loss=loss, burst=burst, seed=seed,
              pc_mode=pc_mode, operator={'model': model, 'co_contraction': co_contraction},
              tool=tool)
    wall = lp.tool.wall_position
    return lp.run(duration, [(0.2, {'target': (wall + depth, 0.0, 0.0), 'duration': reach})])


def oscillation(record: Record) -> float:
    """RMS of the device's x-velocity over the last third (m/s)."""
    v = record.vxm[2 * len(record.vxm) // 3:]
    return float(np.sqrt(np.mean(v * v)))


def diverged(record: Record) -> bool:
    return oscillation(record) > RMS_LIMIT


def delay_threshold(low_ms: float = 0.0, high_ms: float = 200.0, resolution_ms: float = 1.0,
                    duration: float = 4.0, **push_args) -> float | None:
    """The smallest round trip (ms, to ``resolution_ms``) at which the push diverges without
    the controllers (pc_mode 'off'), by bisection on [low, high]: ``low_ms`` if it diverges
    there already, None if not even at ``high_ms``."""
    push_args.update(pc_mode='off', duration=duration)
    if diverged(push(low_ms, **push_args)):
        return low_ms
    if not diverged(push(high_ms, **push_args)):
        return None
    lo, hi = low_ms, high_ms
    while hi - lo > resolution_ms:
        mid = 0.5 * (lo + hi)
        if diverged(push(mid, **push_args)):
            hi = mid
        else:
            lo = mid
    return hi


class MapCell(NamedTuple):
    round_trip_ms: float
    wall_stiffness: float
    co_contraction: float
    stable: bool
    oscillation: float    # m/s, RMS of the device velocity, last third
    peak_force: float     # N, largest contact force
    min_passivity: float  # J, min over steps of min(W_master, W_slave)


def stability_map(round_trips_ms, stiffnesses, co_contractions, pc_mode: str = 'off',
                  duration: float = 4.0, **push_args) -> list[MapCell]:
    """One push per (round trip, wall stiffness, co-contraction)."""
    cells = []
    for rt in round_trips_ms:
        for k in stiffnesses:
            for c0 in co_contractions:
                r = push(rt, wall_stiffness=k, co_contraction=c0, pc_mode=pc_mode,
                         duration=duration, **push_args)
                osc = oscillation(r)
                cells.append(MapCell(float(rt), float(k), float(c0), osc <= RMS_LIMIT, osc,
                                     float(np.abs(r.fxe).max()),
                                     float(min(r.w_master.min(), r.w_slave.min()))))
    return cells
