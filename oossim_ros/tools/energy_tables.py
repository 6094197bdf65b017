"""Run the graph over a grid of delays × passivity-controller modes (and sample times ×
integrators) and print the energy tables (Markdown, docs/results.md) from the bags."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from oossim_ros.blocks.satellite.ideal_loop import contact_run, tumbler_run
from oossim_ros.tools.bag_metrics import run_metrics

ROOT = Path(__file__).resolve().parents[2]


def run_graph(out: Path, *args: str) -> Path:
    cmd = ['bash', str(ROOT / 'scripts' / 'run_sim.sh'), *args, '--out', str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ))
    if r.returncode != 0:
        raise SystemExit(f'run failed: {" ".join(cmd)}\n{r.stderr}')
    return out


def delay_table(out_dir: Path, delays: list[float], modes: list[str], duration: float,
                extra: list[str]) -> str:
    lines = ['| delay (ms) | pc mode | energy ratio across the contact | min(W + E_d) (J) '
             '| min W_c (J) | RMS ‖v2 − v1‖ (m/s) |', '|---|---|---|---|---|---|']
    for d in delays:
        for mode in modes:
            bag = run_graph(out_dir / f'delay{d:g}-{mode}', '--delay-ms', f'{d:g}', '--pc', mode,
                            '--duration', f'{duration:g}', *extra)
            m = run_metrics(bag, 1e-3)
            ratio = ', '.join(f'{r:.3f}' for r in m.energy_ratios) or 'no contact'
            lines.append(f'| {d:g} | {mode} | {ratio} | {m.min_passivity:.3g} '
                         f'| {m.min_channel:.3g} | {m.rms_command_error:.2e} |')
            print(lines[-1], file=sys.stderr, flush=True)
    return '\n'.join(lines)


def period_table(out_dir: Path, periods_ms: list[float], duration: float,
                 extra: list[str]) -> str:
    """Energy ratio per contact through the graph (contact scenario, no delay) and with an
    ideal plant (two spring walls, 2·10⁴ N/m), and the tumbler's energy drift."""
    lines = ['| T (ms) | integrator | graph: energy ratio across the contact '
             '| ideal plant: worst / mean ratio per bounce | tumbler 60 s: H/H0 − 1 (end, max) '
             '| tumbler: max ‖L − L0‖ (N·m·s) |', '|---|---|---|---|---|---|']
    for t_ms in periods_ms:
        T = t_ms * 1e-3
        for integ in ('euler', 'passive'):
            bag = run_graph(out_dir / f'T{t_ms:g}-{integ}', '--rate', f'{1 / T:g}',
                            '--integrator', integ, '--duration', f'{duration:g}', *extra)
            m = run_metrics(bag, T)
            graph = ', '.join(f'{r:.3f}' for r in m.energy_ratios) or 'no contact'
            ratios, _, _ = contact_run(integ, T, 2e4)
            h, l_err, _, _ = tumbler_run(integ, T)
            lines.append(f'| {t_ms:g} | {integ} | {graph} | {ratios.max():.5f} / '
                         f'{ratios.mean():.5f} | {h[-1]:+.2e}, {h.max():+.2e} '
                         f'| {l_err.max():.2e} |')
            print(lines[-1], file=sys.stderr, flush=True)
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='energy_tables')
    ap.add_argument('--out-dir', required=True, help='directory for the bags (must not exist)')
    ap.add_argument('--delays', default='0,5,10,20,50')
    ap.add_argument('--modes', default='off,standard,optimal')
    ap.add_argument('--periods-ms', default='1,4,10')
    ap.add_argument('--duration', type=float, default=1.2)
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='passed to every run (e.g. robot_plant.plant=carrier)')
    a = ap.parse_args(argv)
    out = Path(a.out_dir)
    out.mkdir(parents=True)
    extra = [x for item in a.set for x in ('--set', item)]
    if a.delays:
        print(delay_table(out, [float(x) for x in a.delays.split(',')], a.modes.split(','),
                          a.duration, extra))
        print()
    if a.periods_ms:
        print(period_table(out, [float(x) for x in a.periods_ms.split(',')], a.duration,
                           extra))
    return 0


if __name__ == '__main__':
    sys.exit(main())
