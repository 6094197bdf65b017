"""Short summary of a recorded run, read back from its bag (used by run_sim.sh)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from oossim_ros.wire import topics
from oossim_ros.analysis.energy import bag_name

CLOCK, WRENCH, SATELLITE, DIAGNOSTICS = (bag_name(t) for t in (
    topics.CLOCK, topics.FT_WRENCH, topics.SAT_RECORD, topics.DIAGNOSTICS))
WANTED = (CLOCK, WRENCH, SATELLITE, DIAGNOSTICS)


def mcap_file(bag: Path) -> Path:
    if bag.is_file():
        return bag
    files = sorted(bag.glob('*.mcap'))
    if not files:
        raise FileNotFoundError(f'no .mcap file in {bag}')
    return files[0]


def summarize(bag: Path) -> dict:
    steps = 0
    peak_force = 0.0
    energy = []
    diag: dict[str, dict[str, str]] = {}
    with open(mcap_file(bag), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=list(WANTED)):
            if channel.topic == CLOCK:
                steps += 1
            elif channel.topic == WRENCH:
                fo = msg.wrench.force
                peak_force = max(peak_force, float(np.linalg.norm([fo.x, fo.y, fo.z])))
            elif channel.topic == SATELLITE:
                energy.append(msg.kinetic_energy)
            else:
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
            'kinetic_energy_start': energy[0] if energy else float('nan'),
            'kinetic_energy_end': energy[-1] if energy else float('nan'),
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
