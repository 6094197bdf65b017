"""The loop's ceiling: the graph's per-step computation (``runner.pure_loop.run_pure``: the same
blocks, parameters and order as the nodes, no ROS) of a scenario in one Python loop.
Prints steps per second."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from oossim_ros import loop
from oossim_ros.config.run_config import WILDCARD, compose, load_scenario
from oossim_ros.tools.prepare_run import check_consistency
from oossim_ros.runner.pure_loop import run_pure

# the scenarios: of the source tree, else of the installed package
_SOURCE_CONFIG = Path(__file__).resolve().parents[2] / 'config'
CONFIG = _SOURCE_CONFIG if _SOURCE_CONFIG.is_dir() else \
    Path(sys.prefix) / 'share' / 'oossim_ros' / 'config'


def scenario_parameters(scenario: str = 'contact', overrides=()) -> dict:
    """Every node's effective parameters of a scenario file in config/, as run_sim has them."""
    params = compose(load_scenario(CONFIG / f'{scenario}.yaml'), list(overrides))
    check_consistency(params)
    return params


def ceiling_steps_per_second(steps: int = 3000, period: float = 1e-3,
                             plant_kind: str = 'arm') -> float:
    scenario = 'contact' if plant_kind == 'arm' else 'contact_carrier'
    params = scenario_parameters(scenario, [(WILDCARD, 'control_period', period)])
    t0 = time.perf_counter()
    run_pure(params, steps, record=False)
    return (steps + 1) / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(prog='loop_ceiling')
    ap.add_argument('--steps', type=int, default=3000)
    ap.add_argument('--plant', choices=('arm', 'carrier'), default='arm')
    a = ap.parse_args()
    print(f'{ceiling_steps_per_second(a.steps, plant_kind=a.plant):.0f} steps/s')


if __name__ == '__main__':
    main()
