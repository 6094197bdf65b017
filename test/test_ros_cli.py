"""The ROS user's path with the real ROS 2 Jazzy CLI (../shared/tools/ros2cli-jazzy):
run_sim with `ros2` on PATH, the six nodes started by hand with `ros2 run`, and
`ros2 topic echo` joining a running graph. Skipped when the CLI sources are not here."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

import ros2cli
from bag_io import per_step, read_topics
from conftest import ROOT, next_domain_id, run_graph
from oossim_ros import loop
from oossim_ros.wire import topics
from test_graph_e2e import processes_in_domain

pytestmark = pytest.mark.graph     # node graphs in processes of their own

PER_STEP = ['/' + t.name.lstrip('/') for t in loop.PER_STEP]
NODES = ['recorder', 'ft_sensor', 'satellite_dynamics', 'delay_channel', 'tdpa', 'robot_plant']


@pytest.fixture(scope='module')
def cli_bin():
    b = ros2cli.ensure()
    if b is None:
        pytest.skip(f'the real ros2 CLI is not here ({ros2cli.SOURCE}); set OOSSIM_ROS2CLI')
    return b


def cli_env(cli_bin, domain: int) -> dict[str, str]:
    env = ros2cli.env_with_cli(os.environ, cli_bin)
    env.update(ROS_DOMAIN_ID=str(domain), OOSSIM_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', RCUTILS_COLORIZED_OUTPUT='0')
    return env


def kill_groups(*procs: subprocess.Popen) -> None:
    """Whatever of ``procs`` (each a process group's leader) still runs: SIGKILL its group."""
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()


def wait_stepping(bag: Path, timeout: float = 120, size: float = 2e5) -> None:
    """Until the recorder has written some steps (the bag grows per flush; 2e5 bytes: a
    few hundred steps)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and \
            sum(f.stat().st_size for f in bag.glob('*.mcap')) < size:
        time.sleep(0.1)


def assert_complete(bag: Path, steps: int) -> dict:
    data = read_topics(bag)
    for name in PER_STEP:
        assert len(data[name]) == steps + 1, (name, len(data[name]))
    return data


def test_run_sim_with_ros2_on_path(cli_bin, tmp_path):
    domain = next_domain_id()
    env = cli_env(cli_bin, domain)
    assert subprocess.run(['bash', '-c', 'command -v ros2'], env=env,
                          capture_output=True).returncode == 0
    r = run_graph(['--duration', '0.3', '--out', tmp_path / 'bag'], env, 240)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == str(tmp_path / 'bag')
    assert (tmp_path / 'bag' / 'metadata.yaml').is_file()
    assert_complete(tmp_path / 'bag', 300)
    assert processes_in_domain(domain) == []


def test_six_nodes_started_by_hand_with_ros2_run(cli_bin, tmp_path):
    """As the README shows: one `ros2 run oossim_ros NODE --ros-args --params-file
    config/contact.yaml` per terminal (the recorder with -p bag_dir:=DIR); the plant ends
    after the scenario's duration, Ctrl-C in each other terminal (SIGINT to its process
    group) stops it; every step is in the bag once, the same data as run_sim's."""
    domain = next_domain_id()
    env = cli_env(cli_bin, domain)
    bag = tmp_path / 'hand'
    procs = {}
    try:
        for name in NODES:
            extra = ['-p', f'bag_dir:={bag}'] if name == 'recorder' else []
            procs[name] = subprocess.Popen(
                ['ros2', 'run', 'oossim_ros', name, '--ros-args', '--params-file',
                 str(ROOT / 'config/contact.yaml'), *extra], env=env, cwd=tmp_path,
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, process_group=0)
        out, _ = procs['robot_plant'].communicate(timeout=180)
        assert procs['robot_plant'].returncode == 0, out
        assert 'finished: 1000 steps' in out
        t0 = time.monotonic()
        for name in NODES[:-1]:
            os.killpg(procs[name].pid, signal.SIGINT)      # Ctrl-C in its terminal
        for name in NODES[:-1]:
            out, _ = procs[name].communicate(timeout=30)
            assert procs[name].returncode == 0, (name, out)
        assert time.monotonic() - t0 < 10
    finally:
        kill_groups(*procs.values())
    assert processes_in_domain(domain) == []
    hand = assert_complete(bag, 1000)
    ref = run_graph(['--out', tmp_path / 'ref'], dict(os.environ,
                                                        OOSSIM_DOMAIN_ID=str(next_domain_id())))
    assert ref.returncode == 0, ref.stderr
    again = read_topics(tmp_path / 'ref')
    for name in PER_STEP:
        assert per_step(hand[name]) == per_step(again[name]), name


def test_topic_echo_joining_a_lockstep_run_changes_nothing(cli_bin, tmp_path):
    """`ros2 topic echo` joining mid-run: no re-sent step, the data of a run without it."""
    domain = next_domain_id()
    env = cli_env(cli_bin, domain)
    bag = tmp_path / 'observed'
    run = subprocess.Popen(['bash', str(ROOT / 'scripts/run_sim.sh'), '--duration', '6',
                            '--seed', '5', '--out', str(bag)], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, process_group=0)
    echoes = []
    try:
        wait_stepping(bag)
        for topic, msg_type in (('/tdpa/twist', 'geometry_msgs/msg/TwistStamped'),
                                ('/robot/tcp_pose', 'geometry_msgs/msg/PoseStamped'),
                                ('/satellite/pose', 'geometry_msgs/msg/PoseStamped')):
            echoes.append(subprocess.Popen(
                ['ros2', 'topic', 'echo', '--no-daemon', topic, msg_type],
                env=dict(env, PYTHONUNBUFFERED='1'), stdout=subprocess.PIPE,
                stderr=subprocess.PIPE, text=True, process_group=0))
            time.sleep(2.0)
        time.sleep(3.0)
        for e in echoes:
            os.killpg(e.pid, signal.SIGINT)
        outs = [e.communicate(timeout=30)[0] for e in echoes]
        out, err = run.communicate(timeout=240)
    finally:
        kill_groups(run, *echoes)
    assert run.returncode == 0, err
    assert all('stamp:' in o for o in outs), [o[-300:] for o in outs]
    data = assert_complete(bag, 6000)
    plant = [m for _, m, _ in data['/diagnostics'] if m.status[0].name == 'robot_plant'][-1]
    assert {kv.key: kv.value for kv in plant.status[0].values}['lockstep_retries'] == '0'
    clean = run_graph(['--duration', '6', '--seed', '5', '--out', tmp_path / 'clean'],
                      dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id())))
    assert clean.returncode == 0, clean.stderr
    ref = read_topics(tmp_path / 'clean')
    for name in PER_STEP:
        assert per_step(data[name]) == per_step(ref[name]), name


def test_topic_echo_of_a_composed_run_gets_every_step_after_it_matched(cli_bin, tmp_path):
    """A composed run hands its messages over in the process (no DDS subscription inside
    it); `ros2 topic echo` joining from outside is matched by the publisher and from then
    on receives every step, in order (its history holds what it has not printed yet; what
    it still had to take when the run ended may be cut), and the bag has every step once."""
    import re
    import threading
    domain = next_domain_id()
    env = cli_env(cli_bin, domain)
    bag = tmp_path / 'composed'
    steps = 8000
    run = subprocess.Popen(['bash', str(ROOT / 'scripts/run_sim.sh'), '--composed',
                            '--duration', str(steps / 1000), '--out', str(bag)], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           process_group=0)
    echo, lines = None, []
    try:
        wait_stepping(bag, size=2e4)
        echo = subprocess.Popen(
            ['ros2', 'topic', 'echo', '--no-daemon', '--qos-reliability', 'reliable',
             '--qos-depth', str(steps), '/tdpa/twist', 'geometry_msgs/msg/TwistStamped'],
            env=dict(env, PYTHONUNBUFFERED='1'), stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, process_group=0)
        reader = threading.Thread(target=lambda: lines.extend(echo.stdout), daemon=True)
        reader.start()
        out, err = run.communicate(timeout=240)
        last = f'sec: {steps // 1000}'
        deadline = time.monotonic() + 120           # the echo prints its backlog
        while time.monotonic() < deadline and not any(last in x for x in lines[-40:]):
            time.sleep(0.2)
        time.sleep(0.5)
        os.killpg(echo.pid, signal.SIGINT)
        echo.communicate(timeout=30)
        reader.join(timeout=10)
    finally:
        kill_groups(run, *([echo] if echo else []))
    assert run.returncode == 0, err
    echoed = ''.join(lines)
    stamps = [int(s) * 10**9 + int(n) for s, n in
              re.findall(r'sec: (\d+)\n\s+nanosec: (\d+)', echoed)]
    assert len(stamps) > 500, echoed[-500:]
    assert stamps == list(range(stamps[0], stamps[0] + 1_000_000 * len(stamps), 1_000_000))
    assert_complete(bag, steps)
    assert processes_in_domain(domain) == []


def test_param_set_live_during_a_run(cli_bin, tmp_path):
    """`ros2 param set` on a running lockstep graph: a live parameter is accepted and put
    into effect at a step boundary (recorded with its step), a read-only or out-of-range
    one is refused with the reason and changes nothing."""
    import yaml
    domain = next_domain_id()
    env = cli_env(cli_bin, domain)
    bag = tmp_path / 'live'
    run = subprocess.Popen(['bash', str(ROOT / 'scripts/run_sim.sh'), '--duration', '20',
                            '--delay-ms', '20', '--out', str(bag)], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           process_group=0)

    def param(*args):
        r = subprocess.run(['ros2', 'param', *args[:1], '--no-daemon', '--timeout', '20',
                            *args[1:]], env=env,
                           capture_output=True, text=True, timeout=60)
        return r.stdout + r.stderr

    try:
        wait_stepping(bag)
        assert 'Set parameter successful' in param('set', '/tdpa', 'pc_mode', 'optimal')
        refused = param('set', '/tdpa', 'beta_max', '2.0')
        assert 'Setting parameter failed' in refused and 'read-only' in refused, refused
        refused = param('set', '/delay_channel', 'delay_ms', '-5.0')
        assert 'Setting parameter failed' in refused and 'out of range' in refused, refused
        assert 'Set parameter successful' in param('set', '/delay_channel', 'delay_ms', '10.0')
        assert 'String value is: optimal' in param('get', '/tdpa', 'pc_mode')
        out, err = run.communicate(timeout=240)
    finally:
        kill_groups(run)
    assert run.returncode == 0, err
    data = read_topics(bag)
    changes = [yaml.safe_load(m.data) for _, m, _ in data['/oossim/parameter_changes']]
    by_node = {c['node']: c for c in changes}
    assert set(by_node) == {'/tdpa', '/delay_channel'}, changes
    assert by_node['/tdpa']['changes'] == {'pc_mode': {'old': 'standard', 'new': 'optimal'}}
    assert by_node['/delay_channel']['changes']['delay_ms'] == {'old': 20.0, 'new': 10.0}
    k = by_node['/delay_channel']['step']
    rec = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m
           for _, m, _ in data['/delay/record']}
    assert rec[(k - 1) * 1_000_000].requested_delay == pytest.approx(0.020)
    assert rec[k * 1_000_000].requested_delay == pytest.approx(0.019)   # one sample a step
    assert rec[(k + 10) * 1_000_000].requested_delay == pytest.approx(0.010)
    assert 0 < k < 20000


def test_pc_mode_off_typed_as_yaml_switches_live_and_back(cli_bin, tmp_path):
    """`ros2 param set /tdpa pc_mode off` (the CLI reads off as YAML: false) during a
    lockstep run: accepted as the mode 'off' (no "Wrong parameter type"), `ros2 param get`
    shows the string, `pc_mode standard` switches back; both switches are in the bag
    (oossim/parameter_changes) at increasing steps, and the run goes on to the end; an
    integer for a double parameter (`delay_ms 5`) is taken as 5.0."""
    import yaml
    domain = next_domain_id()
    env = cli_env(cli_bin, domain)
    bag = tmp_path / 'switch'
    run = subprocess.Popen(['bash', str(ROOT / 'scripts/run_sim.sh'), '--duration', '30',
                            '--delay-ms', '20', '--out', str(bag)], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           process_group=0)

    def param(*args):
        r = subprocess.run(['ros2', 'param', *args[:1], '--no-daemon', '--timeout', '20',
                            *args[1:]], env=env, capture_output=True, text=True, timeout=60)
        return r.stdout + r.stderr

    try:
        wait_stepping(bag)
        out = param('set', '/tdpa', 'pc_mode', 'off')
        assert 'Set parameter successful' in out, out
        assert 'String value is: off' in param('get', '/tdpa', 'pc_mode')
        time.sleep(1.0)
        assert 'Set parameter successful' in param('set', '/tdpa', 'pc_mode', 'standard')
        refused = param('set', '/tdpa', 'pc_mode', 'on')       # YAML true: no such mode
        assert 'Setting parameter failed' in refused, refused
        # an integer for a double, as typed: 5 ms
        assert 'Set parameter successful' in param('set', '/delay_channel', 'delay_ms', '5')
        time.sleep(1.0)
        run.send_signal(signal.SIGINT)          # enough: stop the 30 s run here
        out, err = run.communicate(timeout=120)
    finally:
        kill_groups(run)
    assert run.returncode == 130, err
    assert processes_in_domain(domain) == []
    data = read_topics(bag)
    every = [yaml.safe_load(m.data) for _, m, _ in data['/oossim/parameter_changes']]
    changes = [c for c in every if c['node'] == '/tdpa']
    assert [c['changes'] for c in changes] == [
        {'pc_mode': {'old': 'standard', 'new': 'off'}},
        {'pc_mode': {'old': 'off', 'new': 'standard'}}], every
    (delay,) = [c['changes'] for c in every if c['node'] == '/delay_channel']
    assert delay == {'delay_ms': {'old': 20.0, 'new': 5.0}}
    assert 0 < changes[0]['step'] < changes[1]['step']
    assert 'written_off_J' in changes[1]
    steps = len(per_step(data['/tdpa/record']))
    assert steps > changes[1]['step'] + 100            # it ran on after the switch back
