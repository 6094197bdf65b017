"""Performance of the node graph against the facility's goals (scripts/bench.sh).

Runs the graph: realtime at 1 kHz and at 250 Hz with a 20 ms delay, lockstep as six
processes and composed; measures the no-ROS ceiling and the transport floor; samples
every process's CPU time while the lockstep run steps (steady state: start-up and
shutdown left out) and prints a table, each figure beside its goal, then the CPU per
step of each process (where the time goes).

    scripts/bench.sh [--realtime-duration S] [--lockstep-duration S]
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from oossim_ros import loop
from oossim_ros.wire import topics
from oossim_ros.wire.bag_reader import read_bag
from oossim_ros.analysis.common import bag_name
from oossim_ros.tools.hop_floor import CHAIN_HOPS, measure as hop_floor
from oossim_ros.tools.loop_ceiling import ceiling_steps_per_second
from oossim_ros.tools.processes import nodes_in_domain
from oossim_ros.tools.summary import summarize

ROOT = Path(__file__).resolve().parents[2]


def _cpu_s(pid: int) -> float | None:
    try:
        f = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(f[11]) + int(f[12])) / os.sysconf('SC_CLK_TCK')


class CpuSampler(threading.Thread):
    """Samples (wall ns, {node: CPU s}) of the run's processes every ``period`` s."""

    def __init__(self, domain: int, period: float = 0.5):
        super().__init__(daemon=True)
        self.domain, self.period = domain, period
        self.samples: list[tuple[int, dict[str, float]]] = []
        self.done = threading.Event()

    def run(self):
        while not self.done.wait(self.period):
            cpu = {}
            for pid, name in nodes_in_domain(self.domain).items():
                c = _cpu_s(pid)
                if c is not None:
                    cpu[name] = c
            if cpu:
                self.samples.append((time.time_ns(), cpu))


def run_sim(out: Path, *args: str, sampler: bool = False):
    domain = random.randint(1, 99)
    env = dict(os.environ, OOSSIM_DOMAIN_ID=str(domain))
    s = CpuSampler(domain) if sampler else None
    p = subprocess.Popen(['bash', str(ROOT / 'scripts' / 'run_sim.sh'), *args, '--out', str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    if s is not None:
        s.start()
    stdout, stderr = p.communicate()
    if s is not None:
        s.done.set()
        s.join()
    if p.returncode != 0:
        raise SystemExit(f'bench: run failed ({" ".join(args)}):\n{stderr[-2000:]}')
    return summarize(out), s


def timing(s: dict) -> dict[str, float]:
    return {k: float(v) for k, v in s['diagnostics'].get('robot_plant/timing', {}).items()}


def _record_column(data, topic: topics.Topic, field: str) -> dict[int, float]:
    """{stamp ns: the record's ``field``} of one graph topic (empty if not recorded)."""
    name = bag_name(topic)
    if not data.has(name):
        return {}
    return dict(zip(data.stamp(name).tolist(),
                    data.values(name)[:, data.column(name, field)].tolist()))


def steady_cpu(bag: Path, sampler: CpuSampler) -> tuple[dict[str, float], int, float]:
    """CPU µs per step of each process between the samples at 20 % and 90 % of the
    stepping (from the /clock log times), the steps between them and steps/s."""
    data = read_bag(bag)
    clock = bag_name(topics.CLOCK)
    log = data.log_time(clock) if data.has(clock) else np.zeros(0, np.int64)
    if len(log) < 10 or len(sampler.samples) < 4:
        return {}, 0, 0.0
    t0, t1 = log[0] + 0.2 * (log[-1] - log[0]), log[0] + 0.9 * (log[-1] - log[0])
    inside = [(t, c) for t, c in sampler.samples if t0 <= t <= t1]
    if len(inside) < 2:
        return {}, 0, 0.0
    (ta, a), (tb, b) = inside[0], inside[-1]
    n = int(np.count_nonzero((log >= ta) & (log <= tb)))
    per = {k: (b[k] - a[k]) / n * 1e6 for k in sorted(b) if k in a and n}
    return per, n, n / ((tb - ta) * 1e-9)


def realtime_figures(bag: Path, summary: dict, period: float, delay_s: float) -> dict:
    """sim/wall, late steps, achieved loop delay (the delay channel's output age at the
    command's step plus the command's own transport lag) against the configured delay."""
    tm = timing(summary)
    steps = max(summary['steps'], 1)
    data = read_bag(bag)
    age = _record_column(data, topics.PLANT_RECORD, 'command_age')
    delay = _record_column(data, topics.DELAY_RECORD, 'command_delay')
    achieved = []
    for stamp, a in age.items():
        cmd = stamp - int(round(a * 1e9))
        if cmd in delay:
            achieved.append(delay[cmd] + a - period)
    achieved = np.array(achieved)
    within = float(np.mean(np.abs(achieved - delay_s) <= 1e-3 + 1e-9)) if len(achieved) else 0.0
    wall = tm.get('wall_time_ms', 0) * 1e-3
    return {'sim_wall': steps * period / wall if wall else 0.0,
            'late': tm.get('late_steps', 0) / steps, 'overruns': tm.get('overruns', 0),
            'skipped': tm.get('skipped_steps', 0), 'held': summary['held_commands'] / steps,
            'within': within, 'achieved_p50': float(np.median(achieved)) if len(achieved) else 0,
            'achieved_n': len(achieved)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='bench')
    ap.add_argument('--realtime-duration', type=float, default=60.0,
                    help='simulated (= wall) seconds of each realtime run')
    ap.add_argument('--lockstep-duration', type=float, default=10.0,
                    help='simulated seconds of the lockstep runs')
    a = ap.parse_args(argv)
    rows: list[tuple[str, str, str, bool | None]] = []
    with tempfile.TemporaryDirectory(prefix='oossim-bench-') as tmp:
        t = Path(tmp)
        for rate, label in ((1000, 'realtime 1 kHz'), (250, 'realtime 250 Hz')):
            s, _ = run_sim(t / f'rt{rate}', '--timing', 'realtime', '--rate', str(rate),
                           '--delay-ms', '20', '--duration', f'{a.realtime_duration:g}')
            f = realtime_figures(t / f'rt{rate}', s, 1.0 / rate, 0.020)
            rows += [
                (f'{label}, six processes, {a.realtime_duration:g} s: simulated / wall time',
                 f"{f['sim_wall']:.4f}", '>= 0.999', f['sim_wall'] >= 0.999),
                (f'{label}: steps run more than one period late', f"{100 * f['late']:.2f} % "
                 f"({f['overruns']:.0f} overruns, {f['skipped']:.0f} steps skipped)",
                 '<= 0.1 %', f['late'] <= 0.001 and f['skipped'] == 0),
                (f'{label}, 20 ms delay: steps whose loop delay is within ±1 ms of 20 ms',
                 f"{100 * f['within']:.2f} % (median {1e3 * f['achieved_p50']:.1f} ms, "
                 f"{f['achieved_n']} steps)", '>= 99.9 %', f['within'] >= 0.999),
                (f'{label}: steps without the command of their own step',
                 f"{100 * f['held']:.1f} %", '-', None)]
        ls, sampler = run_sim(t / 'ls', '--duration', f'{a.lockstep_duration:g}', sampler=True)
        per, n, rate_steady = steady_cpu(t / 'ls', sampler)
        co, _ = run_sim(t / 'co', '--composed', '--duration', f'{a.lockstep_duration:g}')
        ceiling = ceiling_steps_per_second()
        os.environ['ROS_DOMAIN_ID'] = str(random.randint(100, 199))   # private, like run_sim
        two, one = hop_floor(2000), hop_floor(2000, in_process=True)
    sep, comp = timing(ls)['steps_per_wall_second'], timing(co)['steps_per_wall_second']
    depth = int(timing(ls).get('pipeline_depth', 0))
    cpu = sum(per.values())
    published = len(loop.PER_STEP)
    delivered = published + sum(loop.consumers().values())   # recorder + loop
    hop = two['hop_p50_us'] * 1e-6
    floor_sep = (depth + 1) / (CHAIN_HOPS * hop)
    cpu_bound = os.cpu_count() / (cpu * 1e-6) if cpu else 0.0
    rows += [
        (f'lockstep, six processes, arm (L = 3, pipeline depth {depth}): steps per wall s',
         f'{sep:.0f} (steady {rate_steady:.0f})', '>= 1000', sep >= 1000),
        ('lockstep, composed (one process, one executor)', f'{comp:.0f}', '>= 2000',
         comp >= 2000),
        ('CPU per simulated step, all processes (lockstep, steady state)', f'{cpu / 1e3:.2f} ms '
         f'over {n} steps', '<= 1.2 ms', 0 < cpu <= 1200),
        ('ceiling: pure modules in one loop, no ROS', f'{ceiling:.0f} steps/s', '-', None),
        ('ratio to the ceiling: six processes / composed',
         f'{sep / ceiling:.2f} / {comp / ceiling:.2f}', '-', None),
        ('transport floor (hop_floor): one hop p50 / p99, two processes; one process',
         f"{two['hop_p50_us']:.0f} / {two['hop_p99_us']:.0f} µs; "
         f"{one['hop_p50_us']:.0f} / {one['hop_p99_us']:.0f} µs", '-', None),
        (f'bounds: transport ({depth + 1} steps in flight over {CHAIN_HOPS} hops) / CPU '
         f'({os.cpu_count()} cores ÷ CPU per step)', f'{floor_sep:.0f} / {cpu_bound:.0f} steps/s',
         '-', None),
        ('ratio of six processes to those bounds', f'{sep / floor_sep:.2f} / '
         f'{sep / cpu_bound if cpu_bound else 0:.2f}', '-', None),
        ('messages per step: published / delivered (recorder + loop)',
         f'{published} / {delivered}', '-', None)]
    print('| figure | measured | goal | met |\n|---|---|---|---|')
    for name, value, goal, ok in rows:
        print(f"| {name} | {value} | {goal} | {'-' if ok is None else ('yes' if ok else 'no')} |")
    print('\nCPU per simulated step by process (lockstep, steady state, µs):')
    print('  ' + '  '.join(f'{k} {v:.0f}' for k, v in per.items()) + f'  total {cpu:.0f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
