"""Parameter table, scenario files and run composition (pure)."""

from pathlib import Path

import pytest

from oossim_ros import loop
import yaml

from oossim_ros.config.schema import NODE_PARAMETERS, ParameterError, validate_node
from oossim_ros.config.run_config import compose, load_scenario, parse_set, to_ros_parameters
from oossim_ros.tools import prepare_run

CONFIG = Path(__file__).resolve().parents[1] / 'config'


def test_every_parameter_has_description_and_valid_default():
    for node, specs in NODE_PARAMETERS.items():
        assert len({s.name for s in specs}) == len(specs), node
        for s in specs:
            assert s.description, (node, s.name)
            assert s.validate(s.default, node) == s.default


@pytest.mark.parametrize('scenario', sorted(p.stem for p in CONFIG.glob('*.yaml')))
def test_scenarios_compose(scenario):
    params = compose(load_scenario(CONFIG / f'{scenario}.yaml'), [])
    servicer = params['robot_plant']['servicer']
    assert servicer == (scenario == 'capture')
    assert set(params) == {key for key, _, _ in loop.graph(servicer)} | {'recorder'}
    # what the nodes are started with parses back to the same values (the servicer's
    # sections keyed by their full names, /servicer/tdpa)
    assert {k.lstrip('/'): v['ros__parameters'] for k, v in yaml.safe_load(
        to_ros_parameters(params)).items()} == params


def test_a_namespaced_parameters_file_keys_every_node_by_its_full_name():
    from oossim_ros.config.run_config import check_namespace
    params = compose(load_scenario(CONFIG / 'contact.yaml'), [])
    doc = yaml.safe_load(to_ros_parameters(params, check_namespace('/servicer/')))
    assert set(doc) == {f'/servicer/{n}' for n in NODE_PARAMETERS if n != 'servicer_arm'}
    assert doc['/servicer/tdpa']['ros__parameters'] == params['tdpa']
    assert check_namespace('a/b_2') == 'a/b_2' and check_namespace('') == ''
    for bad in ('9lives', 'a//b', 'a-b', 'a b'):
        with pytest.raises(ParameterError, match='not a valid ROS namespace'):
            check_namespace(bad)


@pytest.mark.parametrize('item, message', [
    ('tdpa.pc_mode=fancy', "'tdpa.pc_mode' = 'fancy' is not allowed; allowed: one of off | standard | optimal"),
    ('robot_plant.mockup_mass=-1', "'robot_plant.mockup_mass' = -1.0 is out of range"),
    ('satellite_dynamics.inertia=[1, 2]', "'satellite_dynamics.inertia' = [1, 2] has 2 values"),
    ('delay_channel.delay_ms=.nan', "'delay_channel.delay_ms' = nan is not finite"),
])
def test_bad_values_name_the_parameter(item, message):
    node, name, value = parse_set(item)
    with pytest.raises(ParameterError) as exc:
        compose({}, [(node, name, value)])
    assert message in str(exc.value)


@pytest.mark.parametrize('item, message', [
    ('nonode.x=1', "unknown node 'nonode'"),
    ('tdpa.nothing=1', "unknown parameter 'tdpa.nothing'"),
    ('tdpa', 'node.param=value'),
])
def test_unknown_node_or_parameter(item, message):
    with pytest.raises(ParameterError, match=message):
        parse_set(item)


def test_overrides_take_precedence(tmp_path):
    out = tmp_path / 'p.yaml'
    rc = prepare_run.main(['--config-dir', str(CONFIG), '--scenario', 'contact', '--rate', '250',
                           '--seed', '5', '--pc', 'off', '--delay-ms', '20', '--set',
                           'tdpa.pc_mode=standard', '--bag-dir', 'b', '--output', str(out)])
    assert rc == 0
    p = {k: v['ros__parameters'] for k, v in yaml.safe_load(out.read_text()).items()}
    assert {p[n]['control_period'] for n in p if 'control_period' in p[n]} == {0.004}
    assert p['ft_sensor']['seed'] == 5 and p['recorder']['seed'] == 5
    assert p['tdpa']['pc_mode'] == 'standard' and p['delay_channel']['delay_ms'] == 20.0
    assert p['recorder']['scenario'] == 'contact'


def test_prepare_run_reports_bad_scenario(tmp_path, capsys):
    rc = prepare_run.main(['--config-dir', str(CONFIG), '--scenario', 'nope', '--bag-dir', 'b',
                           '--output', str(tmp_path / 'p.yaml')])
    assert rc == 2 and "unknown scenario 'nope'" in capsys.readouterr().err


def test_validate_node_defaults():
    assert validate_node('tdpa', {})['pc_mode'] == 'standard'


def test_prepare_run_checks_push_schedule_shape(tmp_path, capsys):
    rc = prepare_run.main(['--config-dir', str(CONFIG), '--scenario', 'free_float', '--set',
                           'robot_plant.push_schedule=[0.1, 0.1, 5.0]', '--bag-dir', 'b',
                           '--output', str(tmp_path / 'p.yaml')])
    assert rc == 2 and 'push_schedule needs groups of 8' in capsys.readouterr().err


@pytest.mark.parametrize('args,depth', [([], 100), (['--timing', 'realtime'], 1),
                                        (['--timing', 'realtime', '--set',
                                          'tdpa.input_depth=7'], None)])
def test_input_depth_follows_the_timing_mode(tmp_path, args, depth):
    """input_depth 0 resolves (in each node, from its own timing) to 100 (lockstep: every
    step kept) or 1 (realtime: only the newest input, no backlog); an explicit value stays."""
    from oossim_ros.config.schema import resolved_input_depth
    out = tmp_path / 'p.yaml'
    assert prepare_run.main(['--config-dir', str(CONFIG), '--bag-dir', 'b', '--output', str(out),
                             *args]) == 0
    params = yaml.safe_load(out.read_text())
    loop = ['ft_sensor', 'satellite_dynamics', 'delay_channel', 'tdpa', 'robot_plant']
    got = {n: resolved_input_depth(params[n]['ros__parameters']) for n in loop}
    if depth is None:
        assert got['tdpa'] == 7 and got['ft_sensor'] == 1
    else:
        assert set(got.values()) == {depth}


@pytest.mark.parametrize('item', ['tdpa.control_period=0.002', 'ft_sensor.seed=3',
                                  'robot_plant.timing=realtime'])
def test_graph_wide_parameter_on_one_node_is_refused(item):
    with pytest.raises(ParameterError, match=f"'{item.split('.')[1].split('=')[0]}' is "
                                             'graph-wide'):
        parse_set(item)


def test_scenario_setting_a_graph_wide_value_on_one_node_is_refused():
    scenario = {'/**': {'control_period': 0.001}, 'tdpa': {'control_period': 0.002}}
    with pytest.raises(ParameterError, match=r"graph-wide 'control_period' for tdpa \(0.002\) "
                                             r"apart from the graph \('/\*\*': 0.001\)"):
        compose(scenario, [])


def test_rate_sets_the_sample_time_of_every_node(tmp_path):
    out = tmp_path / 'p.yaml'
    assert prepare_run.main(['--config-dir', str(CONFIG), '--bag-dir', 'b', '--output', str(out),
                             '--rate', '500']) == 0
    params = yaml.safe_load(out.read_text())
    assert {n: v['ros__parameters']['control_period'] for n, v in params.items()} == \
        {n: 0.002 for n in NODE_PARAMETERS if n != 'servicer_arm'}


def test_command_line_sections_of_a_node(tmp_path):
    """What a node's command line gives it: its own section and -p must be known to it;
    a wildcard section may carry other nodes' parameters."""
    from oossim_ros.config.run_config import ros_args_sections
    f = tmp_path / 's.yaml'
    f.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'seed': 1, 'bag_dir': 'x'}},
                                 'tdpa': {'ros__parameters': {'pc_mode': 'off'}},
                                 '/ns/tdpa': {'ros__parameters': {'beta_max': 2.0}},
                                 'ft_sensor': {'ros__parameters': {'bias': [0] * 6}}}))
    own, wild = ros_args_sections(['tdpa', '--ros-args', '--params-file', str(f), '-p',
                                   'observer:=delay', '--', 'x'], 'tdpa')
    assert own == {'pc_mode', 'beta_max', 'observer'} and wild == {'seed', 'bag_dir'}


def test_prepare_run_errors_are_run_sim_errors(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        prepare_run.main(['--config-dir', str(CONFIG), '--bag-dir', 'b', '--output',
                          str(tmp_path / 'p.yaml'), '--duration', 'abc'])
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert err.startswith("run_sim: error: argument --duration: invalid float value: 'abc'")
    assert 'usage: prepare_run' not in err


# --- the blocks' parameters: one schema with the nodes' ---------------------------------------
def _block_configs():
    from oossim_ros.config import blocks
    return {'arm_plant': blocks.ArmConfig, 'carrier_plant': blocks.CarrierConfig,
            'ft_sensor_model': blocks.FtSensorConfig, 'delay_model': blocks.DelayConfig,
            'ft_compensation': blocks.FtCompensationConfig,
            'passivity': blocks.PassivityConfig}


# block parameter -> the node parameter it is (same quantity, another name)
RENAMED = {('arm_plant', 'backend'): ('robot_plant', 'plant_backend'),
           ('arm_plant', 'latency_periods'): ('robot_plant', 'arm_latency_periods'),
           ('arm_plant', 'servo_bandwidth'): ('robot_plant', 'arm_servo_bandwidth'),
           ('carrier_plant', 'latency_periods'): ('robot_plant', 'carrier_latency_periods'),
           ('ft_sensor_model', 'cutoff_hz'): ('ft_sensor', 'filter_cutoff')}


def test_every_block_parameter_has_description_and_valid_default():
    from dataclasses import fields
    from oossim_ros.config.schema import BLOCK_PARAMETERS
    configs = _block_configs()
    assert set(configs) == set(BLOCK_PARAMETERS)
    for block, specs in BLOCK_PARAMETERS.items():
        assert [f.name for f in fields(configs[block])] == [s.name for s in specs], block
        for s in specs:
            assert s.description, (block, s.name)
            assert s.validate(s.default) == s.default
        configs[block]()          # the defaults satisfy the constraints between them too


def test_block_parameters_have_the_ranges_of_the_node_parameters():
    """A quantity that is a node's and a block's parameter has one range (the block's Spec is
    the node's or derived from it); the only block parameter of its name with another range
    is the blocks' stream seed (a node derives it, e.g. delay_channel seed + 1)."""
    from oossim_ros.config.schema import BLOCK_PARAMETERS
    node_specs = [(n, s) for n, specs in NODE_PARAMETERS.items() for s in specs]
    shared = 0
    for block, specs in BLOCK_PARAMETERS.items():
        for s in specs:
            if (block, s.name) in RENAMED:
                node, name = RENAMED[block, s.name]
                same = [t for n, t in node_specs if n == node and t.name == name]
                assert len(same) == 1
            else:
                same = [t for _, t in node_specs if t.name in (s.name, 'measurement_' + s.name)]
            if s.name == 'seed':
                continue
            for t in same:
                assert (s.min, s.max, s.choices, s.unit) == (t.min, t.max, t.choices, t.unit), \
                    (block, s.name, t.name)
                shared += 1
    assert shared > 40


def test_nodes_build_their_blocks_from_their_parameters():
    from oossim_ros.config.blocks import ArmConfig, CarrierConfig, DelayConfig, FtSensorConfig
    from oossim_ros.config.schema import defaults
    rp = {**defaults('robot_plant'), 'plant_backend': 'pinocchio', 'arm_latency_periods': 5,
          'arm_servo_bandwidth': 12.0, 'carrier_latency_periods': 2, 'contact_stiffness': 3e4,
          'servo_kp_rot': 5e5}
    arm, carrier = ArmConfig.from_node(rp), CarrierConfig.from_node(rp)
    assert (arm.backend, arm.latency_periods, arm.servo_bandwidth) == ('pinocchio', 5, 12.0)
    assert arm.contact_stiffness == carrier.contact_stiffness == 3e4
    assert carrier.latency_periods == 2 and carrier.servo_kp_rot == 5e5
    assert arm.mockup_inertia == carrier.mockup_inertia == tuple(rp['mockup_inertia'])
    ft = FtSensorConfig.from_node({**defaults('ft_sensor'), 'filter_cutoff': 30.0})
    assert ft.cutoff_hz == 30.0 and ft.range_force == (2500.0,) * 3
    assert ft.noise_force_std == 0.0 and ft.seed == 0     # FtCompensation adds the noise
    dc = {**defaults('delay_channel'), 'measurement_delay_ms': 7.0, 'delay_ms': 3.0}
    assert DelayConfig.from_node(dc, 'measurement_', 4).delay_ms == 7.0
    assert DelayConfig.from_node(dc, '', 4).delay_ms == 3.0
    with pytest.raises(ParameterError, match=r"measurement path\): parameter 'variation_ms'"):
        prepare_run.check_consistency({'delay_channel': {**dc, 'measurement_variation_ms': 9.0}})
