"""The loop table (oossim_ros.loop): a closed signal flow, every topic published by one
block, the conditional ports, and the lists derived from it."""

from oossim_ros import loop
from oossim_ros.config.schema import NODE_PARAMETERS
from oossim_ros.wire import topics as t
from oossim_ros.runner.pure_loop import run_pure


def _resolved_ports(servicer):
    """(key, inputs, outputs) of every node of the graph, topics as the root sees them."""
    for key, b, ns in loop.graph(servicer):
        p = dict(loop.SERVICER_SETTINGS.get(key, {})) if servicer else {}
        yield (key, [(loop.resolved(x.topic, ns), x) for x in loop.inputs(b.node, p)],
               [(loop.resolved(x.topic, ns), x) for x in loop.outputs(b.node, p)])


def test_every_input_is_the_output_of_exactly_one_block():
    for servicer in (False, True):           # the one-robot graph and the capture's
        publishers = {}
        for key, _, outs in _resolved_ports(servicer):
            for topic, _ in outs:
                assert topic not in publishers, f'{topic.name} published by two blocks'
                publishers[topic] = key
        for key, ins, _ in _resolved_ports(servicer):
            for topic, _ in ins:
                assert topic in publishers, f'{key} reads {topic.name}, which nobody publishes'
                assert publishers[topic] != key
                assert topic.type in t.LAYOUTS      # a fixed layout: decoded by field count
    assert len(list(_resolved_ports(True))) == len(loop.BLOCKS) + len(loop.CHAIN) + 1


def test_the_loop_is_closed_robot_ft_satellite_delay_tdpa_robot():
    chain = ['robot_plant', 'ft_sensor', 'satellite_dynamics', 'delay_channel', 'tdpa',
             'robot_plant']
    for src, dst in zip(chain, chain[1:]):
        produced = {p.topic for p in loop.outputs(src)}
        assert produced & {p.topic for p in loop.inputs(dst) if p.group}, (src, dst)


def test_every_block_is_a_node_of_the_schema_and_every_condition_a_parameter():
    for b in loop.BLOCKS:
        names = {s.name for s in NODE_PARAMETERS[b.node]}
        for p in b.inputs + b.outputs:
            for cond in (p.when, p.unless):
                if cond:
                    assert cond.partition('=')[0] in names, (b.node, cond)


def test_conditional_ports_follow_the_parameters():
    assert [p.topic for p in loop.inputs('satellite_dynamics')] == [t.FT_WRENCH]
    assert [p.topic for p in loop.inputs('satellite_dynamics', {'measurement_path': True})] \
        == [t.DELAY_WRENCH]
    relay = {p.topic: p.group for p in loop.inputs('delay_channel', {'measurement_path': True})}
    assert relay == {t.SAT_TWIST: 'step', t.FT_WRENCH: 'measurement'}
    assert t.DELAY_WRENCH not in [p.topic for p in loop.outputs('delay_channel')]
    realtime = loop.inputs('delay_channel', {'timing': 'realtime'})
    assert [(p.topic, p.group) for p in realtime] == [(t.SAT_TWIST, 'step'),
                                                      (t.PLANT_RECORD, '')]


def test_consumers_count_the_step_inputs_in_every_configuration():
    assert loop.consumers() == {t.FT_RAW: 1, t.TCP_POSE: 2, t.TCP_TWIST: 2, t.TCP_ACCEL: 1,
                                t.FT_WRENCH: 2, t.SAT_TWIST: 2, t.DELAY_TWIST: 1,
                                t.TDPA_TWIST: 1}
    measured = loop.consumers({'satellite_dynamics': {'measurement_path': True},
                               'delay_channel': {'measurement_path': True}})
    assert measured[t.FT_WRENCH] == 2 and measured[t.DELAY_WRENCH] == 1


def test_derived_topic_lists():
    assert len(loop.ALL) == len(set(loop.ALL)) == 22
    # the display topics (docs/display.md): recorded, never per step
    display = {t.ROBOT_DESCRIPTION, t.JOINT_STATES, t.HALL_MARKERS}
    assert display <= set(loop.ALL) and not display & set(loop.ANY_STEP)
    assert t.ROBOT_STATUS in loop.ALL and t.ROBOT_STATUS not in loop.PER_STEP
    assert t.DELAY_WRENCH not in loop.PER_STEP and t.DELAY_WRENCH in loop.ANY_STEP
    assert set(loop.ANY_STEP) - set(loop.PER_STEP) == {t.DELAY_WRENCH}
    assert {t.DIAGNOSTICS, t.PARAMETERS, t.PARAMETER_CHANGES} <= set(loop.ALL)
    assert t.RECORDER_MATCHED not in loop.ALL      # a start-up report, not recorded
    # the capture's graph: the servicer's chain and arm topics besides, under servicer/
    capture = loop.recorded(True)
    assert set(loop.ALL) < set(capture) and len(capture) == len(set(capture))
    extra = {x.name for x in capture} - {x.name for x in loop.ALL}
    assert all(n.startswith('servicer/') for n in extra)
    assert {'servicer/arm/state', 'servicer/arm/command', 'servicer/tdpa/twist',
            'servicer/diagnostics', 'servicer/oossim/parameters'} <= extra
    assert set(loop.recorded_per_step(False)) == set(loop.ANY_STEP)
    assert t.within('servicer', t.ARM_COMMAND) in loop.recorded_per_step(True)


def test_the_pure_loop_is_the_same_at_every_pipeline_depth_and_feels_the_contact():
    from oossim_ros.tools.loop_ceiling import scenario_parameters
    runs = [run_pure(scenario_parameters('contact', [('robot_plant', 'pipeline_depth', d)]),
                          400) for d in (0, -1)]
    assert set(runs[0]) == set(runs[1]) == set(loop.PER_STEP) - {t.CLOCK}
    for topic in runs[0]:
        assert runs[0][topic].shape[0] == 401
        assert (runs[0][topic] == runs[1][topic]).all(), topic.name
    fx = runs[0][t.FT_WRENCH][:, 0]
    assert fx[:100].max() < 5 < -fx.min()          # free flight, then the wall pushes back


def test_the_pure_loop_runs_the_measurement_path():
    from oossim_ros.tools.loop_ceiling import scenario_parameters
    out = run_pure(scenario_parameters('contact', [
        ('delay_channel', 'measurement_path', True),
        ('delay_channel', 'measurement_delay_ms', 5.0)]), 300)
    delayed, direct = out[t.DELAY_WRENCH], out[t.FT_WRENCH]
    assert (delayed[5:] == direct[:-5]).all() and delayed[5:].any()
