"""Performance of the node graph against the facility's goals (scripts/bench.sh).

Runs the graph: the pure computation alone (``block_costs``: where its time goes);
lockstep composed and as six processes, sampling every process's CPU time while it steps
(steady state: start-up and shutdown left out), with and without the display topics;
realtime composed at 1 kHz and as six processes at 500 and 250 Hz, 20 ms delay (the
playout point's exact steps and holds); the capture scenario composed and as processes.
Prints a table, each figure beside its goal, then the CPU per step of each process.

    scripts/bench.sh [--realtime-duration S] [--lockstep-duration S] [--capture-duration S]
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
from oossim_ros.tools.block_costs import costs as block_costs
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
    """sim/wall, late steps, the loop delay achieved (the delay channel's output age at
    the command's step plus the command's age beyond one step) against the configured one,
    and the playout point's holds (steps that applied an older command than j − A)."""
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
    exact = float(np.mean(np.abs(achieved - delay_s) <= 1e-9)) if len(achieved) else 0.0
    wall = tm.get('wall_time_ms', 0) * 1e-3
    return {'sim_wall': steps * period / wall if wall else 0.0,
            'late': tm.get('late_steps', 0) / steps, 'overruns': tm.get('overruns', 0),
            'skipped': tm.get('skipped_steps', 0), 'held': summary['held_commands'] / steps,
            'within': within, 'exact': exact,
            'achieved_p50': float(np.median(achieved)) if len(achieved) else 0,
            'achieved_n': len(achieved)}


Row = tuple[str, str, str, 'bool | None']


def _realtime_rows(label: str, f: dict, duration: float) -> list[Row]:
    return [
        (f'{label}, {duration:g} s: simulated / wall time', f"{f['sim_wall']:.4f}", '>= 0.999',
         f['sim_wall'] >= 0.999),
        (f'{label}: steps run more than one period late', f"{100 * f['late']:.2f} % "
         f"({f['overruns']:.0f} overruns, {f['skipped']:.0f} steps skipped)", '<= 0.1 %',
         f['late'] <= 0.001 and f['skipped'] == 0),
        (f'{label}, 20 ms delay: steps whose loop delay is within ±1 ms of 20 ms',
         f"{100 * f['within']:.2f} % (exact: {100 * f['exact']:.2f} %; median "
         f"{1e3 * f['achieved_p50']:.1f} ms, {f['achieved_n']} steps)", '>= 99.9 %',
         f['within'] >= 0.999),
        (f'{label}: playout holds (a command older than j − A applied)',
         f"{100 * f['held']:.2f} %", '-', None)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='bench')
    ap.add_argument('--realtime-duration', type=float, default=60.0,
                    help='simulated (= wall) seconds of each realtime run')
    ap.add_argument('--lockstep-duration', type=float, default=10.0,
                    help='simulated seconds of the lockstep runs')
    ap.add_argument('--capture-duration', type=float, default=22.0,
                    help='simulated seconds of the capture runs (the scenario: 22)')
    a = ap.parse_args(argv)
    rows: list[Row] = []
    per_block, pure_us = block_costs('contact', 3000)
    capture_us = block_costs('capture', 1000)[1]
    rows += [
        ('pure computation per step, contact (arm): the blocks in one loop, no ROS',
         f'{pure_us / 1e3:.3f} ms ({1e6 / pure_us:.0f} steps/s)', '<= 0.25 ms (>= 4000 steps/s)',
         pure_us <= 250),
        ("pure computation per step, the capture's hall", f'{capture_us / 1e3:.2f} ms',
         '<= 1 ms', capture_us <= 1000)]
    cpu_by: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory(prefix='oossim-bench-') as tmp:
        t = Path(tmp)
        lock = f'{a.lockstep_duration:g}'
        co, sco = run_sim(t / 'co', '--composed', '--duration', lock, sampler=True)
        cpu_by['composed'] = steady_cpu(t / 'co', sco)[0]
        ls, sls = run_sim(t / 'ls', '--duration', lock, sampler=True)
        per, n, rate_steady = steady_cpu(t / 'ls', sls)
        cpu_by['six processes'] = per
        nd, snd = run_sim(t / 'nd', '--duration', lock, '--set', 'robot_plant.display_rate=0',
                          sampler=True)
        no_display = sum(steady_cpu(t / 'nd', snd)[0].values())
        comp, sep = timing(co)['steps_per_wall_second'], timing(ls)['steps_per_wall_second']
        cpu = sum(per.values())
        busiest = max(per.items(), key=lambda kv: kv[1]) if per else ('-', 0.0)
        rows += [
            ('lockstep, composed (one process, in-process delivery): steps per wall s',
             f'{comp:.0f}', '>= 2500', comp >= 2500),
            ('lockstep, six processes: steps per wall s', f'{sep:.0f} (steady {rate_steady:.0f})',
             '>= 900', sep >= 900),
            ('six processes: the busiest process, CPU per step',
             f'{busiest[1] / 1e3:.2f} ms ({busiest[0]})', '<= 0.6 ms', busiest[1] <= 600),
            ('six processes: all processes, CPU per step', f'{cpu / 1e3:.2f} ms over {n} steps',
             '<= 2.0 ms', 0 < cpu <= 2000),
            ('display topics (30 Hz): CPU per step they add, six processes',
             f'{(cpu - no_display):+.0f} µs ({no_display / 1e3:.2f} ms without)', '-', None)]
        for args, label, period in ((('--composed', '--rate', '1000'),
                                     'realtime 1 kHz, composed', 1e-3),
                                    (('--rate', '500'), 'realtime 500 Hz, six processes', 2e-3),
                                    (('--rate', '250'), 'realtime 250 Hz, six processes', 4e-3)):
            name = label.split(',')[0].replace(' ', '_') + ('c' if '--composed' in args else 'p')
            s, _ = run_sim(t / name, '--timing', 'realtime', *args, '--delay-ms', '20',
                           '--duration', f'{a.realtime_duration:g}')
            rows += _realtime_rows(label, realtime_figures(t / name, s, period, 0.020),
                                   a.realtime_duration)
        cap = f'{a.capture_duration:g}'
        for args, label, goal in ((('--composed',), 'composed', 30), ((), 'as processes', 60)):
            t0 = time.monotonic()
            run_sim(t / f'cap{label[0]}', '--scenario', 'capture', '--duration', cap, *args)
            wall = time.monotonic() - t0
            rows.append((f'capture, {cap} s simulated, {label}: wall time of run_sim',
                         f'{wall:.0f} s', f'<= {goal} s', wall <= goal))
    published = len(loop.PER_STEP)
    delivered = published + sum(loop.consumers().values())   # recorder + loop
    rows.append(('messages per step: published / delivered (recorder + loop)',
                 f'{published} / {delivered}', '-', None))
    print('| figure | measured | goal | met |\n|---|---|---|---|')
    for name, value, goal, ok in rows:
        print(f"| {name} | {value} | {goal} | {'-' if ok is None else ('yes' if ok else 'no')} |")
    print('\nCPU per simulated step by process (lockstep, steady state, µs):')
    for mode, p in cpu_by.items():
        print(f'  {mode}: ' + '  '.join(f'{k} {v:.0f}' for k, v in p.items()) +
              f'  total {sum(p.values()):.0f}')
    print('\nPure computation per step by block (contact, µs; tools/block_costs):')
    print('  ' + '  '.join(f'{k} {v:.0f}' for k, v in per_block.items()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
