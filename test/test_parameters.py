"""Parameter table, scenario files and run composition (pure)."""

from pathlib import Path

import pytest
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
    assert set(params) == set(NODE_PARAMETERS)
    # what the nodes are started with parses back to the same values
    assert {k: v['ros__parameters'] for k, v in yaml.safe_load(
        to_ros_parameters(params)).items()} == params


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
        {n: 0.002 for n in NODE_PARAMETERS}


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
