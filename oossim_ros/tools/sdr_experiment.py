"""Structural Deformation Ratio experiment: run the graph with the sdr scenario (or read a
bag), print the SDR table and write the plots.

    python -m oossim_ros.tools.sdr_experiment [--delay-ms MS] [--rate HZ] [--set n.p=v ...]
        [--out DIR] [--settle-steps N] [--plots DIR] [--json FILE]
    python -m oossim_ros.tools.sdr_experiment --bag DIR [...]      (analyse a recorded run)
    python -m oossim_ros.tools.sdr_experiment --print-schedule     (config/sdr.yaml's lines)
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from oossim_ros.analysis.sdr import analyze_sdr, schedule_yaml, sdr_schedule

ROOT = Path(__file__).resolve().parents[2]


def run_graph(out: Path, passthrough: list[str]) -> Path:
    """scripts/run_sim.sh --scenario sdr ... --out OUT; returns the bag directory."""
    cmd = ['bash', str(ROOT / 'scripts' / 'run_sim.sh'), '--scenario', 'sdr', *passthrough,
           '--out', str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ))
    if r.returncode != 0:
        raise SystemExit(f'run failed ({r.returncode}): {" ".join(cmd)}\n{r.stderr}')
    lines = r.stdout.strip().splitlines()
    print('\n'.join(lines[:-1]), file=sys.stderr)     # run_sim's summary
    return Path(lines[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='sdr_experiment', description=__doc__.split('\n')[0])
    ap.add_argument('--print-schedule', action='store_true',
                    help="print config/sdr.yaml's robot_plant lines (duration, profile, schedule)")
    ap.add_argument('--bag', help='analyse this recorded run instead of running the graph')
    ap.add_argument('--delay-ms')
    ap.add_argument('--rate')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE')
    ap.add_argument('--out', help='bag directory of the run (must not exist)')
    ap.add_argument('--settle-steps', type=int, default=0,
                    help='robot sample = first sample after the pulse + this many steps')
    ap.add_argument('--plots', help='write the PNG plots into this directory')
    ap.add_argument('--json', help='write the result as JSON to this file')
    a = ap.parse_args(argv)
    if a.print_schedule:
        print(schedule_yaml(sdr_schedule()), end='')
        return 0
    if a.bag:
        bag = Path(a.bag)
    else:
        passthrough: list[str] = []
        for opt, val in (('--delay-ms', a.delay_ms), ('--rate', a.rate)):
            if val is not None:
                passthrough += [opt, val]
        for item in a.set:
            passthrough += ['--set', item]
        from datetime import datetime, timezone
        out = Path(a.out) if a.out else ROOT / 'runs' / (
            'sdr-' + datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ'))
        bag = run_graph(out, passthrough)
    result = analyze_sdr(bag, settle_steps=a.settle_steps)
    if result is None:
        print(f'sdr_experiment: {bag} has no half-sine pushes', file=sys.stderr)
        return 1
    print(result.table())
    if a.plots:
        for p in result.plot(a.plots):
            print(p, file=sys.stderr)
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(result.to_json(), indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
