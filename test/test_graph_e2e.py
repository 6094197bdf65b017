"""End-to-end: the real node graph in separate processes, read back from the bag."""

import numpy as np
import pytest
import yaml

from oossim_ros import loop
from oossim_ros.wire import topics
from oossim_ros.runner.pure_loop import run_pure
from bag_io import mcap_metadata, per_step, read_topics, stamp_ns

pytestmark = pytest.mark.graph     # node graphs in processes of their own

PER_STEP = ['/' + t.name.lstrip('/') for t in loop.PER_STEP]
STEPS = 800   # 0.8 s at 1 kHz: approach, contact (~0.22 s), bounce


def diagnostics(data):
    """Every node's counters by node and stamp (status[0]; the order of arrival and the
    plant's wall-clock status[1] left out)."""
    return sorted((m.status[0].name, stamp_ns(m), [(kv.key, kv.value) for kv in
                                                    m.status[0].values])
                  for _, m, _ in data['/diagnostics'])


@pytest.fixture(scope='module')
def contact_run(tmp_path_factory):
    """One short lockstep contact run shared by the checks below."""
    import os
    from conftest import next_domain_id, run_graph, SimRun
    bag = tmp_path_factory.mktemp('contact') / 'bag'
    env = dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id()))
    proc = run_graph(['--duration', STEPS / 1000, '--seed', '3', '--out', bag], env, 240)
    return SimRun(proc, bag)


def test_run_succeeds_and_prints_bag_last(contact_run):
    r = contact_run
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[-1] == str(r.bag)
    assert any(line.startswith(f'steps: {STEPS} ') for line in lines), r.stdout
    assert (r.bag / 'metadata.yaml').is_file() and (r.bag / 'bag_0.mcap').is_file()


def test_every_topic_recorded_once_per_step_with_increasing_stamps(contact_run):
    data = read_topics(contact_run.bag)
    diag = [m for _, m, _ in data['/diagnostics'] if m.status[0].name == 'robot_plant'][-1]
    retries = int({kv.key: kv.value for kv in diag.status[0].values}['lockstep_retries'])
    for name in PER_STEP:
        msgs = data.get(name)
        assert msgs, f'{name} missing from the bag'
        stamps = [stamp_ns(m) for _, m, _ in msgs]
        assert len(per_step(msgs)) == STEPS + 1, (name, len(stamps))
        if retries == 0:      # a lockstep re-send (a lost message, heavy load) repeats a step
            assert len(stamps) == STEPS + 1, (name, len(stamps))
            assert all(b > a for a, b in zip(stamps, stamps[1:])), name
        assert all(b >= a for a, b in zip(stamps, stamps[1:])), name
        assert stamps[0] == 0 and stamps[-1] == STEPS * 1_000_000
    meta = yaml.safe_load((contact_run.bag / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert all(counts[n] == len(data[n]) for n in PER_STEP)
    assert info['message_count'] == sum(len(v) for v in data.values())


def test_bag_stores_parameters_scenario_seed_version(contact_run):
    meta = mcap_metadata(contact_run.bag)
    assert meta['oossim']['scenario'] == 'contact' and meta['oossim']['seed'] == '3'
    assert meta['oossim']['package_version'] == '0.1.0'
    run_params = yaml.safe_load(meta['oossim']['run_parameters'])
    assert run_params['robot_plant']['ros__parameters']['duration'] == STEPS / 1000
    nodes = [yaml.safe_load(t) for t in meta['oossim_nodes'].values()]
    by_node = {n['node'].lstrip('/'): n['parameters'] for n in nodes}
    assert set(by_node) == {'ft_sensor', 'satellite_dynamics', 'delay_channel', 'tdpa',
                            'robot_plant', 'recorder'}
    assert by_node['ft_sensor']['seed'] == 3
    assert by_node['tdpa']['pc_mode'] == 'standard'


def test_contact_bounce_does_not_gain_energy(contact_run):
    data = read_topics(contact_run.bag)
    force = np.array([m.wrench.force.x for _, m, _ in data['/ft_sensor/wrench']])
    vx = np.array([m.twist.linear.x for _, m, _ in data['/satellite/twist']])
    truth = np.array([m.contact_wrench.force.x for _, m, _ in data['/robot/record']])
    assert truth.min() < -50, 'the mock-up never touched the contact object'
    contact = np.flatnonzero(truth < -1.0)
    before, after = vx[contact[0] - 5], vx[contact[-1] + 5:]
    assert before == pytest.approx(0.05, abs=1e-3)
    assert np.all(after < 0), 'no bounce'
    assert abs(after.mean()) <= before
    # the compensated sensor tracks the true contact force
    assert np.abs(force - truth).max() < 5.0 + 0.05 * np.abs(truth).max()


def test_every_node_final_diagnostics_reach_the_bag(contact_run):
    """Each node's last counters (published at shutdown) are recorded at the final stamp."""
    data = read_topics(contact_run.bag)
    final = sorted(m.status[0].name for _, m, _ in data['/diagnostics']
                   if stamp_ns(m) == STEPS * 1_000_000)
    assert final == ['delay_channel', 'ft_sensor', 'robot_plant', 'satellite_dynamics', 'tdpa']


def test_the_graph_computes_exactly_what_the_pure_loop_computes(contact_run):
    """runner.pure_loop.run_pure (the blocks' steps in one Python loop, no ROS) and the node graph of
    the same scenario and seed: every per-step topic's fields bit-identical."""
    from oossim_ros.config.run_config import WILDCARD
    from oossim_ros.tools.loop_ceiling import scenario_parameters
    from oossim_ros.wire import cdr
    params = scenario_parameters('contact', [(WILDCARD, 'seed', 3),
                                             ('robot_plant', 'duration', STEPS / 1000)])
    pure = run_pure(params)
    data = read_topics(contact_run.bag)
    assert set(pure) == set(loop.PER_STEP) - {topics.CLOCK}
    for topic, fields in pure.items():
        assert fields.shape == (STEPS + 1, len(topics.LAYOUTS[topic.type])), topic.name
        raws = per_step(data['/' + topic.name])
        recorded = np.array([cdr.decode_stamped(r, fields.shape[1]).values for r in raws])
        assert np.array_equal(recorded, fields), topic.name
    assert np.abs(pure[topics.FT_WRENCH]).max() > 10      # the run has its contact


def test_the_graph_runs_under_a_namespace_with_the_same_data(run_sim, contact_run):
    """--namespace servicer: every topic but /clock under /servicer/, each step's data as
    without it (the first 300 steps of the same seed), the summary and the analysis read
    the namespaced bag."""
    from oossim_ros.analysis.common import node_parameters
    from oossim_ros.wire.bag_reader import read_bag
    r = run_sim('--duration', '0.3', '--seed', '3', '--namespace', '/servicer', name='ns')
    assert r.returncode == 0, r.stderr
    assert 'steps: 300 ' in r.stdout and 'peak contact force: 0.00' not in r.stdout
    ns, plain = read_topics(r.bag), read_topics(contact_run.bag)
    assert all(n == '/clock' or n.startswith('/servicer/') for n in ns)
    for name in PER_STEP:
        spaced = name if name == '/clock' else '/servicer' + name
        assert per_step(ns[spaced]) == per_step(plain[name])[:301], name
    params, _ = node_parameters(read_bag(r.bag))
    assert params['robot_plant']['duration'] == 0.3
    bad = run_sim('--namespace', '9lives', name='bad_ns')
    assert bad.returncode == 2 and "namespace '9lives'" in bad.stderr


def test_lockstep_runs_are_deterministic(run_sim, contact_run):
    """Same scenario and seed: identical data on every topic (raw CDR bytes)."""
    again = run_sim('--duration', str(STEPS / 1000), '--seed', '3', name='again')
    assert again.returncode == 0, again.stderr
    a, b = read_topics(contact_run.bag), read_topics(again.bag)
    for name in PER_STEP:
        assert per_step(a[name]) == per_step(b[name]), name
    # diagnostics of several nodes interleave by arrival: compare them per node and stamp;
    # the plant's wall-clock status (status[1], '/timing') is the only part that may differ
    assert diagnostics(a) == diagnostics(b)
    other = run_sim('--duration', '0.05', '--seed', '4', name='other_seed')
    c = read_topics(other.bag)
    n = len(c['/ft_sensor/wrench'])
    assert [r for _, _, r in c['/ft_sensor/wrench']] != [r for _, _, r in a['/ft_sensor/wrench'][:n]]


def test_re_sent_steps_are_recorded_once_and_change_nothing(run_sim, contact_run):
    """A 1 ms lockstep timeout makes the plant re-send a step at nearly every clock tick
    (10 ms; the loop takes longer than 1 ms): the nodes answer each re-send from cache, the
    recorder keeps each step once, and the data equal those of the normal run."""
    r = run_sim('--duration', str(STEPS / 1000), '--seed', '3',
                '--set', 'robot_plant.lockstep_timeout=0.001',
                '--set', 'robot_plant.lockstep_max_retries=1000', name='resent')
    assert r.returncode == 0, r.stderr
    a, b = read_topics(contact_run.bag), read_topics(r.bag)
    plant = [m for _, m, _ in b['/diagnostics'] if m.status[0].name == 'robot_plant'][-1]
    counters = {kv.key: int(kv.value) for kv in plant.status[0].values}
    assert counters['lockstep_retries'] > 30 and counters['lockstep_misses'] == 0
    assert int(mcap_metadata(r.bag)['oossim_recorder']['repeats_dropped']) > 30
    for name in PER_STEP:
        assert len(b[name]) == STEPS + 1, (name, len(b[name]))
        assert [raw for _, _, raw in b[name]] == per_step(a[name]), name


def test_pipelined_and_sequential_lockstep_give_identical_data(run_sim, contact_run):
    """The default run computes with pipeline depth 3 (the arm's latency); depth 0 is the
    sequential order: every topic's data and every node's diagnostics are the same."""
    seq = run_sim('--duration', str(STEPS / 1000), '--seed', '3',
                  '--set', 'robot_plant.pipeline_depth=0', name='sequential')
    assert seq.returncode == 0, seq.stderr
    a, b = read_topics(contact_run.bag), read_topics(seq.bag)
    for name in PER_STEP:
        assert per_step(a[name]) == per_step(b[name]), name
    assert diagnostics(a) == diagnostics(b)
    depth = {m.status[0].name: {kv.key: kv.value for kv in m.status[1].values}
             for _, m, _ in a['/diagnostics']
             if m.status[0].name == 'robot_plant' and len(m.status) > 1}
    assert depth['robot_plant']['pipeline_depth'] == '3'


def test_node_parameters_by_hand(tmp_path):
    """A node started by hand: an int for a double is taken, a '/**' section may hold
    other nodes' parameters, a bad value in its own section exits 2 naming it."""
    import os
    import shutil
    import signal
    import subprocess
    import time
    import yaml
    from conftest import next_domain_id
    exe = shutil.which('tdpa')
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()))
    good = tmp_path / 'good.yaml'
    good.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'seed': 4, 'bag_dir': 'x',
                                                                'control_period': 0.001}},
                                    'tdpa': {'ros__parameters': {'pc_mode': 'optimal'}}}))
    p = subprocess.Popen([exe, '--ros-args', '--params-file', str(good), '-p', 'beta_max:=2'],
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    time.sleep(6)
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=30)
    assert p.returncode == 0, out
    assert 'ready; waiting for delay/twist' in out
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump({'tdpa': {'ros__parameters': {'beta_max': -1.0}}}))
    r = subprocess.run([exe, '--ros-args', '--params-file', str(bad)], env=env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "'tdpa.beta_max' = -1.0 is out of range" in r.stderr
    typo = tmp_path / 'typo.yaml'
    typo.write_text(yaml.safe_dump({'tdpa': {'ros__parameters': {'beta_maxx': 1.0}}}))
    r = subprocess.run([exe, '--ros-args', '--params-file', str(typo)], env=env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "unknown parameter 'tdpa.beta_maxx'" in r.stderr
    r = subprocess.run([exe, '--ros-args', '-p', 'beta_max:=abc'], env=env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "'tdpa.beta_max' = 'abc' is not a number" in r.stderr


def test_free_float_push_momentum_equals_impulse(run_sim):
    r = run_sim('--scenario', 'free_float', '--duration', '0.4',
                '--set', 'ft_sensor.noise_force_std=0.0', '--set', 'ft_sensor.noise_torque_std=0.0')
    assert r.returncode == 0, r.stderr
    data = read_topics(r.bag)
    v = np.array([[m.twist.linear.x, m.twist.linear.y, m.twist.linear.z]
                  for _, m, _ in data['/satellite/twist']])
    f = np.array([m.wrench.force.x for _, m, _ in data['/ft_sensor/wrench']])
    impulse = f.sum() * 1e-3
    assert impulse == pytest.approx(2.0, rel=0.01)          # 20 N for 0.1 s
    assert 100 * v[-1, 0] == pytest.approx(impulse, rel=0.005)
    assert np.abs(v[-1, 1:]).max() < 1e-3
    tcp = np.array([m.twist.linear.x for _, m, _ in data['/robot/tcp_twist']])
    assert tcp[-1] == pytest.approx(v[-1, 0], rel=0.01)     # the robot renders the drift


@pytest.mark.parametrize('args, message', [
    (['--set', 'robot_plant.contact_stiffness=-5'], "'robot_plant.contact_stiffness' = -5.0"),
    (['--pc', 'sometimes'], "'tdpa.pc_mode' = 'sometimes'"),
    (['--set', 'tdpa.no_such=1'], "unknown parameter 'tdpa.no_such'"),
    (['--scenario', 'nowhere'], "unknown scenario 'nowhere'"),
])
def test_bad_parameter_fails_before_start_naming_it(run_sim, args, message):
    r = run_sim(*args)
    assert r.returncode == 2
    assert message in r.stderr
    assert not r.bag.exists()


def test_node_rejects_bad_parameter_at_startup(tmp_path):
    """A node started directly with an out-of-range value exits 2 naming it."""
    import os
    import shutil
    import subprocess
    from conftest import next_domain_id
    exe = shutil.which('tdpa')
    assert exe, 'tdpa executable not installed'
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()))
    r = subprocess.run([exe, '--ros-args', '-p', 'beta_max:=-1.0'], capture_output=True,
                       text=True, timeout=60, env=env)
    assert r.returncode == 2
    assert "parameter 'tdpa.beta_max' = -1.0 is out of range" in r.stderr


def test_realtime_mode_runs_on_the_wall_clock(run_sim):
    import time
    t0 = time.monotonic()
    r = run_sim('--timing', 'realtime', '--rate', '100', '--duration', '1.0')
    assert r.returncode == 0, r.stderr
    data = read_topics(r.bag)
    clock = data['/clock']
    assert len(clock) == 101
    # log (receive) times span about the simulated second
    span = (clock[-1][0] - clock[0][0]) * 1e-9
    assert 0.9 < span < 1.5, span
    assert time.monotonic() - t0 > 1.0


def test_realtime_keeps_time_and_records_every_step(run_sim):
    """250 Hz for 3 s: simulated time keeps up with the wall clock (a tolerant ratio: a
    loaded machine delays ticks, the plant then runs the due steps), and every step the
    plant ran is in the bag once."""
    r = run_sim('--timing', 'realtime', '--rate', '250', '--duration', '3.0',
                '--delay-ms', '20')
    assert r.returncode == 0, r.stderr
    data = read_topics(r.bag)
    plant = [m for _, m, _ in data['/diagnostics'] if m.status[0].name == 'robot_plant'][-1]
    timing = {kv.key: float(kv.value) for kv in plant.status[1].values}
    assert 750 * 4e-3 / (timing['wall_time_ms'] * 1e-3) >= 0.9, timing
    for name in ('/clock', '/robot/tcp_pose', '/robot/record'):
        stamps = [stamp_ns(m) for _, m, _ in data[name]]
        assert stamps == [k * 4_000_000 for k in range(751)], name
    age = np.array([m.command_age for _, m, _ in data['/robot/record']])
    assert np.all(age[1:] >= 4e-3 - 1e-12)        # a command is at least one step old


def test_realtime_playout_point_gives_the_configured_loop_delay(run_sim):
    """Composed, 1 kHz for 3 s, 20 ms delay, playout point A = 2: the plant applies the
    command stamped j − 2 at step j and the delay channel takes 2 ms off, so the loop's
    delay (the delay channel's output age at the command's step plus the command's age
    beyond one step) is exactly 20 ms at every step whose command came in time (age
    A + 1 steps); a loaded machine makes some late (held: older), never earlier."""
    r = run_sim('--timing', 'realtime', '--composed', '--duration', '3.0', '--delay-ms', '20')
    assert r.returncode == 0, r.stderr
    data = read_topics(r.bag)
    age = {stamp_ns(m): m.command_age for _, m, _ in data['/robot/record']}
    delay = {stamp_ns(m): m.command_delay for _, m, _ in data['/delay/record']}
    pairs = np.array([(a, delay[s - int(round(a * 1e9))] + a - 1e-3)
                      for s, a in age.items() if s - int(round(a * 1e9)) in delay])
    on_time = np.isclose(pairs[:, 0], 3e-3, rtol=0, atol=1e-9)
    assert on_time.sum() >= 0.3 * len(pairs), np.unique(pairs[:, 0], return_counts=True)
    np.testing.assert_allclose(pairs[on_time, 1], 0.020, rtol=0, atol=1e-9)
    started = pairs[:, 0] >= 3e-3 - 1e-9            # (the first A steps hold the initial)
    assert np.all(pairs[started, 1] >= 0.020 - 1e-9)
    rec = [m for _, m, _ in data['/delay/record']]
    assert all(m.requested_delay == pytest.approx(0.020) for m in rec)
    assert all(m.command_delay == pytest.approx(0.018) for m in rec)


def processes_in_domain(domain: int) -> list[int]:
    """PIDs of live processes started with this ROS_DOMAIN_ID."""
    from oossim_ros.tools.processes import in_domain
    return list(in_domain(domain))


def test_sigint_stops_everything_and_leaves_a_readable_bag(tmp_path):
    import os
    import signal
    import subprocess
    import time
    from conftest import ROOT, next_domain_id
    domain = next_domain_id()
    started = time.time() - 1
    bag = tmp_path / 'interrupted'
    proc = subprocess.Popen(['bash', str(ROOT / 'scripts/run_sim.sh'), '--duration', '600',
                             '--out', str(bag)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=dict(os.environ, OOSSIM_DOMAIN_ID=str(domain)))
    deadline = time.monotonic() + 90
    # wait until the recorder has flushed a few hundred steps (the file grows per flush)
    while time.monotonic() < deadline and sum(f.stat().st_size for f in bag.glob('*.mcap')) < 3e5:
        time.sleep(0.2)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert time.monotonic() - t0 < 5.0
    assert proc.returncode == 130
    assert out.strip().splitlines()[-1] == str(bag)
    assert processes_in_domain(domain) == []
    from pathlib import Path
    left = [f.name for f in Path('/dev/shm').glob('*fastrtps*') if f.stat().st_mtime >= started
            and f.name.startswith(('fastrtps_', 'sem.fastrtps_'))]
    from oossim_ros.ros.middleware.shm_clean import in_use
    assert [f for f in left if f'/dev/shm/{f}' not in in_use()] == [], left
    data = read_topics(bag)
    n = len(data['/clock'])
    assert n > 50, n
    # the loop's topics were all recorded up to the stop, within the steps in flight: the
    # plant runs up to its pipeline depth (3) ahead of the commands, so 3 + 1 steps
    for name in PER_STEP:
        assert abs(len(data[name]) - n) <= 3 + 1, (name, len(data[name]), n)


def test_composed_process_gives_the_same_results(run_sim, contact_run):
    """All six nodes in one process: same topics, byte-identical data."""
    composed = run_sim('--composed', '--duration', str(STEPS / 1000), '--seed', '3',
                       name='composed')
    assert composed.returncode == 0, composed.stderr
    a, b = read_topics(contact_run.bag), read_topics(composed.bag)
    assert set(a) == set(b)
    for name in PER_STEP:
        assert per_step(a[name]) == per_step(b[name]), name


def test_a_timed_out_run_leaves_no_node_behind():
    """The harness: a run past its test's timeout is stopped with its whole graph."""
    import os
    import subprocess
    from conftest import next_domain_id, run_graph
    domain = next_domain_id()
    with pytest.raises(subprocess.TimeoutExpired):
        run_graph(['--duration', '600'], dict(os.environ, OOSSIM_DOMAIN_ID=str(domain)), 6)
    assert processes_in_domain(domain) == []
