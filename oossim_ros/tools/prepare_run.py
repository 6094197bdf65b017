"""Compose and validate a run's parameters before anything starts (used by run_sim.sh).

Writes the effective ros__parameters file of every node; on a bad value exits 2 with
a message naming the parameter and its allowed range.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from oossim_ros import loop
from oossim_ros.blocks.delay.delay_line import path_model
from oossim_ros.config.schema import DOUBLE, GRAPH, INT, ParameterError, spec_of
from oossim_ros.blocks.robot.pushes import PushSchedule
from oossim_ros.config.run_config import (WILDCARD, check_namespace, compose, load_scenario,
                                          parse_set, to_ros_parameters)


# run_sim's flags: (--flag, node, parameter it sets); --rate sets T = 1/rate
FLAGS = (('duration', 'robot_plant', 'duration'), ('delay_ms', 'delay_channel', 'delay_ms'),
         ('pc', 'tdpa', 'pc_mode'), ('integrator', 'satellite_dynamics', 'integrator'),
         ('jitter_ms', 'delay_channel', 'jitter_ms'),
         ('loss', 'delay_channel', 'loss_probability'),
         ('delay_variation_ms', 'delay_channel', 'variation_ms'),
         ('measurement_delay_ms', 'delay_channel', 'measurement_delay_ms'),
         ('timing', WILDCARD, 'timing'), ('rate', WILDCARD, 'control_period'),
         ('playout_periods', WILDCARD, 'playout_periods'), ('seed', WILDCARD, 'seed'))


def graph_spec(name: str):
    return next(s for s in GRAPH if s.name == name)


def _implied(flag: str, value) -> list[tuple[str, str, object]]:
    """What a flag sets besides its own parameter."""
    if flag == 'delay_variation_ms':
        return [('delay_channel', 'variation_kind', 'random' if value else 'none')]
    if flag == 'measurement_delay_ms':
        return [('delay_channel', 'measurement_path', True)]
    return []


def overrides_from_args(a: argparse.Namespace) -> list[tuple[str, str, object]]:
    out: list[tuple[str, str, object]] = []
    for flag, node, name in FLAGS:
        value = getattr(a, flag)
        if value is None:
            continue
        if flag == 'rate':
            if value <= 0:
                raise ParameterError(f'--rate {value}: must be > 0 Hz')
            value = 1.0 / value
        out += [(node, name, value)] + _implied(flag, value)
    out += [parse_set(item) for item in a.set]
    return out


def check_consistency(params: dict) -> None:
    """Constraints between parameters that per-parameter ranges cannot express."""
    for ns in ('', 'servicer/') if 'servicer/delay_channel' in params else ('',):
        dc = params[ns + 'delay_channel']
        try:
            path_model(dc, '', 0)
            path_model(dc, 'measurement_', 0)
        except ValueError as exc:
            raise ParameterError(f'{ns}{exc}') from None
        params[ns + 'satellite_dynamics']['measurement_path'] = dc['measurement_path']
    plant = params['robot_plant']
    if plant['servicer']:
        if plant['plant'] != 'hall':
            raise ParameterError(f"robot_plant.plant = {plant['plant']!r}: the capture's graph "
                                 "(servicer: true) needs the plant 'hall'")
        levers = {'robot_plant.servicer_bus_com': plant['servicer_bus_com'],
                  'servicer_arm.bus_com': params['servicer_arm']['bus_com'],
                  'servicer/tdpa.mockup_com': params['servicer/tdpa']['mockup_com']}
        if len({tuple(v) for v in levers.values()}) > 1:
            raise ParameterError('the servicer bus COM differs between ' + ', '.join(
                f'{k} = {v}' for k, v in levers.items()) + ': set the same point in all three')
    elif plant['plant'] == 'hall':
        raise ParameterError("robot_plant.plant = 'hall' needs the capture's graph (the "
                             "graph-wide 'servicer: true', scenario capture)")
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
    for flag, node, name in FLAGS:      # typed as the parameter each flag sets
        spec = graph_spec(name) if node == WILDCARD else spec_of(node, name)
        ap.add_argument('--' + flag.replace('_', '-'),
                        type={DOUBLE: float, INT: int}.get(spec.type, str))
    ap.add_argument('--set', action='append', default=[])
    ap.add_argument('--namespace', default='')
    ap.add_argument('--bag-dir', required=True)
    ap.add_argument('--output', required=True, help='ros__parameters file to write')
    ap.add_argument('--nodes-file', help="file to write the graph's nodes to start besides "
                    'the plant, one section per line (servicer/tdpa: tdpa under servicer/)')
    a = ap.parse_args(argv)
    try:
        scenario_file = Path(a.config_dir) / f'{a.scenario}.yaml'
        if not scenario_file.is_file():
            names = sorted(p.stem for p in Path(a.config_dir).glob('*.yaml'))
            raise ParameterError(f"unknown scenario '{a.scenario}'; scenarios: {', '.join(names)}")
        overrides = overrides_from_args(a)
        overrides += [('recorder', 'bag_dir', a.bag_dir), ('recorder', 'scenario', a.scenario),
                      ('recorder', 'run_parameters_file', a.output)]
        namespace = check_namespace(a.namespace)
        params = compose(load_scenario(scenario_file), overrides)
        check_consistency(params)
    except ParameterError as exc:
        print(f'run_sim: error: {exc}', file=sys.stderr)
        return 2
    Path(a.output).write_text(to_ros_parameters(params, namespace))
    if a.nodes_file:
        Path(a.nodes_file).write_text(''.join(f'{n}\n' for n in graph_nodes(params)))
    return 0


def graph_nodes(params: dict) -> list[str]:
    """The nodes run_sim starts before the plant: the recorder, then the loop table's."""
    return ['recorder'] + [key for key, _, _ in loop.graph(params[loop.PLANT]['servicer'])
                           if key != loop.PLANT]


def cli() -> None:
    """The console script (``<prefix>/lib/oossim_ros/prepare_run``: the launch files run it
    with the package's own interpreter)."""
    sys.exit(main())


if __name__ == '__main__':
    cli()
