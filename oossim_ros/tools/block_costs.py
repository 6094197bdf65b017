"""Where the pure computation's time goes: CPU µs per step of every block of a scenario in
the pure loop (``runner.pure_loop.run_pure``), the plant split into its command (IK), its
physics period and its outputs, and what the loop itself adds (bus, stamp matching).

    .venv/bin/python -m oossim_ros.tools.block_costs [--scenario NAME] [--steps N]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict

from oossim_ros.runner import pure_loop
from oossim_ros.runner.block_runner import BlockRunner
from oossim_ros.runner.plant_stepper import PlantStepper
from oossim_ros.tools.loop_ceiling import scenario_parameters


def _timed(spent: dict, key: str, fn):
    clock = time.process_time

    def wrapper(*args, **kwargs):
        t0 = clock()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[key] += clock() - t0
    return wrapper


def costs(scenario: str = 'contact', steps: int = 3000) -> tuple[dict[str, float], float]:
    """({part: µs per step}, total µs per step) of ``steps`` steps (after 200 to warm up)."""
    params = scenario_parameters(scenario)
    pure_loop.run_pure(params, 200, record=False)
    spent: dict[str, float] = defaultdict(float)
    init = BlockRunner.__init__

    def runner_init(self, node, p, logic, period_ns):
        init(self, node, p, logic, period_ns)
        for g in self._groups.values():
            g.compute = _timed(spent, f'{node} ({g.name})' if g.name != 'step' else node,
                               g.compute)

    stepper_init = PlantStepper.__init__

    def plant_init(self, plant, path, *args, **kwargs):
        stepper_init(self, plant, path, *args, **kwargs)
        plant.advance = _timed(spent, 'robot_plant: physics period', plant.advance)
        path.deliver = _timed(spent, 'robot_plant: command (IK)', path.deliver)
        path.snapshot = _timed(spent, 'robot_plant: outputs', path.snapshot)
        path.outputs = _timed(spent, 'robot_plant: outputs', path.outputs)

    BlockRunner.__init__, PlantStepper.__init__ = runner_init, plant_init
    try:
        t0 = time.process_time()
        pure_loop.run_pure(params, steps, record=False)
        total = time.process_time() - t0
    finally:
        BlockRunner.__init__, PlantStepper.__init__ = init, stepper_init
    per = {k: v / steps * 1e6 for k, v in sorted(spent.items())}
    per['the loop itself (bus, stamp matching, stepper)'] = total / steps * 1e6 - sum(per.values())
    return per, total / steps * 1e6


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='block_costs')
    ap.add_argument('--scenario', default='contact')
    ap.add_argument('--steps', type=int, default=3000)
    a = ap.parse_args(argv)
    per, total = costs(a.scenario, a.steps)
    print(f'CPU µs per step, scenario {a.scenario} (pure loop, {a.steps} steps; includes the '
          'timer calls):')
    for k, v in per.items():
        print(f'  {k:48s} {v:7.1f}')
    print(f'  {"total":48s} {total:7.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
