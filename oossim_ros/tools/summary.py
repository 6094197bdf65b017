"""Short summary of a recorded run, read back from its bag (used by run_sim.sh)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from oossim_ros.wire import topics
from oossim_ros.wire.bag_reader import read_bag
from oossim_ros.analysis.common import resolve


def summarize(bag: Path) -> dict:
    data = read_bag(bag)
    # the bag's names (a graph run under a namespace has them under it)
    CLOCK, WRENCH, SATELLITE, DIAGNOSTICS = (resolve(data, t) for t in (
        topics.CLOCK, topics.FT_WRENCH, topics.SAT_RECORD, topics.DIAGNOSTICS))
    steps = data.count(CLOCK) if data.has(CLOCK) else 0
    peak_force = 0.0
    if data.has(WRENCH):   # NaN forces are left out
        force = np.linalg.norm(data.values(WRENCH)[:, :3], axis=1)
        peak_force = float(np.fmax.reduce(force, initial=0.0))
    energy = data.values(SATELLITE)[:, data.column(SATELLITE, 'kinetic_energy')] \
        if data.has(SATELLITE) else []
    diag: dict[str, dict[str, str]] = {}   # the last status of each name
    for msg in data.messages(DIAGNOSTICS) if data.has(DIAGNOSTICS) else []:
        for st in msg.status:
            diag[st.name] = {kv.key: kv.value for kv in st.values}
    plant = diag.get('robot_plant', {})
    return {'steps': max(steps - 1, 0), 'lockstep_retries': int(plant.get('lockstep_retries', 0)),
            'lockstep_misses': int(plant.get('lockstep_misses', 0)),
            'held_commands': int(plant.get('held_commands', 0)),
            'protective_stops': int(plant.get('protective_stops', 0)),
            'steps_per_wall_second': int(diag.get('robot_plant/timing', {}).get(
                'steps_per_wall_second', 0)),
            'peak_contact_force': peak_force,
            'kinetic_energy_start': float(energy[0]) if len(energy) else float('nan'),
            'kinetic_energy_end': float(energy[-1]) if len(energy) else float('nan'),
            'diagnostics': diag}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    s = summarize(Path(argv[0]))
    print(f"steps: {s['steps']}  lockstep retries: {s['lockstep_retries']}  "
          f"misses: {s['lockstep_misses']}  held commands: {s['held_commands']}  "
          f"({s['steps_per_wall_second']} steps per wall second)")
    if s['protective_stops']:
        print(f"protective stops: {s['protective_stops']} (see robot/status and the plant log)")
    print(f"peak contact force: {s['peak_contact_force']:.2f} N")
    print(f"satellite kinetic energy: start {s['kinetic_energy_start']:.6f} J, "
          f"end {s['kinetic_energy_end']:.6f} J")
    return 0


if __name__ == '__main__':
    sys.exit(main())
