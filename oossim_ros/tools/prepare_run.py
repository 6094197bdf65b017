"""Compose and validate a run's parameters before anything starts (used by run_sim.sh).

Writes the effective ros__parameters file of every node; on a bad value exits 2 with
a message naming the parameter and its allowed range.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from oossim_ros.blocks.delay.delay_line import path_model
from oossim_ros.config.schema import ParameterError
from oossim_ros.blocks.robot.pushes import PushSchedule
from oossim_ros.config.run_config import WILDCARD, compose, load_scenario, parse_set, to_ros_parameters


def overrides_from_args(a: argparse.Namespace) -> list[tuple[str, str, object]]:
    out: list[tuple[str, str, object]] = []
    if a.duration is not None:
        out.append(('robot_plant', 'duration', a.duration))
    if a.delay_ms is not None:
        out.append(('delay_channel', 'delay_ms', a.delay_ms))
    if a.pc is not None:
        out.append(('tdpa', 'pc_mode', a.pc))
    if a.integrator is not None:
        out.append(('satellite_dynamics', 'integrator', a.integrator))
    if a.jitter_ms is not None:
        out.append(('delay_channel', 'jitter_ms', a.jitter_ms))
    if a.loss is not None:
        out.append(('delay_channel', 'loss_probability', a.loss))
    if a.delay_variation_ms is not None:
        out += [('delay_channel', 'variation_ms', a.delay_variation_ms),
                ('delay_channel', 'variation_kind', 'random' if a.delay_variation_ms else 'none')]
    if a.measurement_delay_ms is not None:
        out += [('delay_channel', 'measurement_path', True),
                ('delay_channel', 'measurement_delay_ms', a.measurement_delay_ms)]
    if a.timing is not None:
        out.append((WILDCARD, 'timing', a.timing))
    if a.rate is not None:
        if a.rate <= 0:
            raise ParameterError(f'--rate {a.rate}: must be > 0 Hz')
        out.append((WILDCARD, 'control_period', 1.0 / a.rate))
    if a.seed is not None:
        out.append((WILDCARD, 'seed', a.seed))
    out += [parse_set(item) for item in a.set]
    return out


def check_consistency(params: dict) -> None:
    """Constraints between parameters that per-parameter ranges cannot express."""
    dc = params['delay_channel']
    try:
        path_model(dc, '', 0)
        path_model(dc, 'measurement_', 0)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    params['satellite_dynamics']['measurement_path'] = dc['measurement_path']
    plant = params['robot_plant']
    try:
        PushSchedule(plant['push_schedule'], plant['push_profile'])
    except ValueError as exc:
        raise ParameterError(f'robot_plant.{exc}') from None


class _Parser(argparse.ArgumentParser):
    """Errors as run_sim's own one-line message, exit 2."""

    def error(self, message: str):
        print(f'run_sim: error: {message} (scripts/run_sim.sh --help)', file=sys.stderr)
        sys.exit(2)


def main(argv: list[str] | None = None) -> int:
    ap = _Parser(prog='run_sim', add_help=False)
    ap.add_argument('--config-dir', required=True)
    ap.add_argument('--scenario', default='contact')
    ap.add_argument('--duration', type=float)
    ap.add_argument('--delay-ms', type=float)
    ap.add_argument('--pc')
    ap.add_argument('--integrator')
    ap.add_argument('--jitter-ms', type=float)
    ap.add_argument('--loss', type=float)
    ap.add_argument('--delay-variation-ms', type=float)
    ap.add_argument('--measurement-delay-ms', type=float)
    ap.add_argument('--timing')
    ap.add_argument('--rate', type=float)
    ap.add_argument('--seed', type=int)
    ap.add_argument('--set', action='append', default=[])
    ap.add_argument('--bag-dir', required=True)
    ap.add_argument('--output', required=True, help='ros__parameters file to write')
    a = ap.parse_args(argv)
    try:
        scenario_file = Path(a.config_dir) / f'{a.scenario}.yaml'
        if not scenario_file.is_file():
            names = sorted(p.stem for p in Path(a.config_dir).glob('*.yaml'))
            raise ParameterError(f"unknown scenario '{a.scenario}'; scenarios: {', '.join(names)}")
        overrides = overrides_from_args(a)
        overrides += [('recorder', 'bag_dir', a.bag_dir), ('recorder', 'scenario', a.scenario),
                      ('recorder', 'run_parameters_file', a.output)]
        params = compose(load_scenario(scenario_file), overrides)
        check_consistency(params)
    except ParameterError as exc:
        print(f'run_sim: error: {exc}', file=sys.stderr)
        return 2
    Path(a.output).write_text(to_ros_parameters(params))
    return 0


if __name__ == '__main__':
    sys.exit(main())
