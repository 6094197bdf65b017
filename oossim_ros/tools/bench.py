"""Performance of the node graph against the facility's goals (scripts/bench.sh).

Runs the graph (realtime 1 kHz; lockstep as separate processes and composed), reads the
plant's wall-clock figures from each bag, measures the no-ROS ceiling, prints a table.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from .. import topics
from .hop_floor import CHAIN_HOPS, measure as hop_floor
from .loop_ceiling import ceiling_steps_per_second
from .summary import summarize

ROOT = Path(__file__).resolve().parents[2]


def run(out: Path, *args: str) -> tuple[dict, str]:
    r = subprocess.run(['bash', str(ROOT / 'scripts' / 'run_sim.sh'), *args, '--out', str(out)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f'bench: run failed ({" ".join(args)}):\n{r.stderr[-2000:]}')
    cpu = next((ln for ln in r.stdout.splitlines() if ln.startswith('cpu ')), '')
    return summarize(out), cpu


def timing(s: dict) -> dict[str, float]:
    return {k: float(v) for k, v in s['diagnostics'].get('robot_plant/timing', {}).items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='bench')
    ap.add_argument('--duration', type=float, default=5.0, help='simulated seconds per run')
    a = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix='oossim-bench-') as tmp:
        t = Path(tmp)
        rt, cpu = run(t / 'rt', '--timing', 'realtime', '--duration', f'{a.duration:g}')
        tm = timing(rt)
        steps = max(rt['steps'], 1)
        on_time = 100.0 * (1 - rt['held_commands'] / steps)
        rows += [
            ('realtime 1 kHz, 6 processes: cycles on time (command of step k before step k+1)',
             f'{on_time:.1f} %', '>= 99.9 %', on_time >= 99.9),
            ('realtime: timer period jitter p50 / p99 / max',
             f"{tm.get('period_jitter_p50_us', 0):.0f} / {tm.get('period_jitter_p99_us', 0):.0f}"
             f" / {tm.get('period_jitter_max_us', 0):.0f} µs", '-', None),
            ('realtime: FT measurement -> command at the plant, p50 / p99',
             f"{tm.get('loop_latency_p50_us', 0) / 1e3:.2f} / "
             f"{tm.get('loop_latency_p99_us', 0) / 1e3:.2f} ms", 'p99 <= 2 ms',
             tm.get('loop_latency_p99_us', 1e9) <= 2000),
            ('realtime: steps per wall second (1 kHz wanted)',
             f"{tm.get('steps_per_wall_second', 0):.0f}", '1000', None),
            ('realtime: CPU per node', re.sub(r'^cpu \(share of one core over \d+ ms\): ', '',
                                              cpu).strip(), '-', None)]
        ls, _ = run(t / 'ls', '--duration', f'{a.duration:g}')
        co, _ = run(t / 'co', '--composed', '--duration', f'{a.duration:g}')
        ceiling = ceiling_steps_per_second()
        sep, comp = timing(ls)['steps_per_wall_second'], timing(co)['steps_per_wall_second']
        os.environ['ROS_DOMAIN_ID'] = str(random.randint(100, 199))   # private, like run_sim
        two, one = hop_floor(2000), hop_floor(2000, in_process=True)
        published = len(topics.PER_STEP)
        delivered = published + sum(topics.LOOP_CONSUMERS.values())   # recorder + loop
        pure_s = 1.0 / ceiling
        # rigorous upper bounds from the floor: each message costs at least one hop in
        # one process; in separate processes a step waits at least for CHAIN_HOPS hops
        bound_comp = 1.0 / (pure_s + published * one['hop_p50_us'] * 1e-6)
        bound_sep = 1.0 / (pure_s + CHAIN_HOPS * two['hop_p50_us'] * 1e-6)
        ros_us = (1.0 / comp - pure_s) * 1e6
        rows += [
            ('lockstep, 6 processes: simulated steps per wall second', f'{sep:.0f}',
             '>= 1000', sep >= 1000),
            ('lockstep, composed (one process, one executor)', f'{comp:.0f}', '>= 3000',
             comp >= 3000),
            ('ceiling: pure modules in one loop, no ROS', f'{ceiling:.0f}', '-', None),
            ('ratio to the ceiling: 6 processes / composed',
             f'{sep / ceiling:.2f} / {comp / ceiling:.2f}', '-', None),
            ('transport floor (hop_floor): one message hop, p50 / p99: two processes; '
             'one process',
             f"{two['hop_p50_us']:.0f} / {two['hop_p99_us']:.0f} µs; "
             f"{one['hop_p50_us']:.0f} / {one['hop_p99_us']:.0f} µs", '-', None),
            ('messages per step: published / delivered (recorder + loop)',
             f'{published} / {delivered}', '-', None),
            ('composed: ROS time per step (1/composed − 1/ceiling), per delivery',
             f'{ros_us:.0f} µs, {ros_us / delivered:.0f} µs', '-', None),
            ('upper bound from the floor: 6 processes (pure step + '
             f'{CHAIN_HOPS} hops) / composed (pure step + one hop per message)',
             f'{bound_sep:.0f} / {bound_comp:.0f} steps/s', '-', None)]
    print('| figure | measured | goal | met |\n|---|---|---|---|')
    for name, value, goal, ok in rows:
        print(f"| {name} | {value} | {goal} | {'-' if ok is None else ('yes' if ok else 'no')} |")
    return 0


if __name__ == '__main__':
    sys.exit(main())
