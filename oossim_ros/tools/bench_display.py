"""CPU cost of the display topics: lockstep runs with robot_plant's display_rate 0 (off)
and at the default rate, back to back, alternating; per run the CPU of every process per
simulated step in the steady state (``bench.steady_cpu``: start-up and shutdown left out)
and run_sim's own per-node CPU line (which includes start-up).

    .venv/bin/python -m oossim_ros.tools.bench_display [--duration S] [--pairs N]
                                                      [--scenario NAME] [--rate HZ]
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from oossim_ros.tools.bench import ROOT, CpuSampler, steady_cpu


def run(out: Path, display_rate: float, duration: float, scenario: str):
    domain = random.randint(1, 99)
    sampler = CpuSampler(domain, period=0.25)
    p = subprocess.Popen(['bash', str(ROOT / 'scripts/run_sim.sh'), '--scenario', scenario,
                          '--duration', f'{duration:g}', '--set',
                          f'robot_plant.display_rate={display_rate:g}', '--out', str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ, OOSSIM_DOMAIN_ID=str(domain)))
    sampler.start()
    stdout, stderr = p.communicate()
    sampler.done.set()
    sampler.join()
    if p.returncode != 0:
        raise SystemExit(f'bench_display: run failed:\n{stderr[-2000:]}')
    line = next((x for x in stdout.splitlines() if x.startswith('cpu ')), '')
    per, n, rate = steady_cpu(out, sampler)
    return per, n, rate, line


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='bench_display')
    ap.add_argument('--duration', type=float, default=3.0, help='simulated s of each run')
    ap.add_argument('--pairs', type=int, default=2, help='runs with and without display each')
    ap.add_argument('--scenario', default='contact')
    ap.add_argument('--rate', type=float, default=30.0, help='display_rate of the "on" runs')
    a = ap.parse_args(argv)
    results: dict[float, list] = {0.0: [], a.rate: []}
    with tempfile.TemporaryDirectory(prefix='oossim-bench-display-') as tmp:
        for i in range(a.pairs):
            for rate in (0.0, a.rate):
                per, n, steps_s, line = run(Path(tmp) / f'{i}-{rate:g}', rate, a.duration,
                                            a.scenario)
                results[rate].append(per)
                total = sum(per.values())
                print(f'display_rate {rate:g} Hz, run {i + 1}: {total:.0f} µs CPU per step over '
                      f'{n} steps ({steps_s:.0f} steps/s): ' +
                      '  '.join(f'{k} {v:.0f}' for k, v in per.items()))
                print(f'    run_sim: {line}')
    print('\nmean CPU per simulated step, µs (steady state):')
    nodes = sorted({k for runs in results.values() for per in runs for k in per})
    print('| process | display off | display ' + f'{a.rate:g} Hz | difference |')
    print('|---|---|---|---|')
    for k in nodes + ['total']:
        v = [np.mean([per.get(k, 0.0) if k != 'total' else sum(per.values()) for per in runs])
             for runs in (results[0.0], results[a.rate])]
        print(f'| {k} | {v[0]:.0f} | {v[1]:.0f} | {v[1] - v[0]:+.0f} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
