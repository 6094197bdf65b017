"""`ros2 launch oossim_ros contact.launch.py ...` with the real ROS 2 Jazzy launch system
(../shared/tools/ros2launch-jazzy): the launch file composes the scenario's parameters
as run_sim.sh does, starts the graph, shuts it down when the plant finishes, and the bag
holds the data run_sim.sh records with the same choices and seed. Skipped when the
launch sources are not here."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest

import ros2cli
import ros2launch
from bag_io import per_step, read_topics
from conftest import ROOT, next_domain_id, run_graph
from oossim_ros import loop
from oossim_ros.ros.middleware import shm_clean
from oossim_ros.wire import topics
from test_graph_e2e import processes_in_domain

pytestmark = pytest.mark.graph     # node graphs in processes of their own

DISPLAY = [topics.JOINT_STATES.name, topics.HALL_MARKERS.name, topics.ROBOT_DESCRIPTION.name]


@pytest.fixture(scope='module')
def launch_bin():
    b = ros2launch.ensure()
    if b is None:
        pytest.skip(f'the real ros2 launch is not here ({ros2launch.SOURCE}); set '
                    'OOSSIM_ROS2LAUNCH')
    return b


def launch_env(bin_dir, domain: int, tmp_path) -> dict[str, str]:
    env = ros2cli.env_with_cli(os.environ, bin_dir)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               RCUTILS_COLORIZED_OUTPUT='0', ROS_LOG_DIR=str(tmp_path / 'ros_log'))
    return env


def ros2_launch(env, *args, timeout: float = 240) -> subprocess.CompletedProcess:
    """`ros2 launch ARGS` in a process group of its own; on a timeout the group is killed
    (no node outlives the test)."""
    p = subprocess.Popen(['ros2', 'launch', *args], env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, process_group=0)
    try:
        out, _ = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, 9)
        out, _ = p.communicate()
        raise AssertionError(f'ros2 launch timed out:\n{out[-3000:]}')
    return subprocess.CompletedProcess(p.args, p.returncode, out, '')


def test_ros2_launch_gives_the_bag_of_run_sim(launch_bin, tmp_path):
    """contact.launch.py delay_ms:=20 and run_sim.sh --delay-ms 20 (same duration, seed):
    every per-step topic and the display topics byte for byte the same; launch ends by
    itself when the plant finishes (exit 0), every node stopped, no shared memory left."""
    domain = next_domain_id()
    started = time.time() - 1
    bag = tmp_path / 'launched'
    r = ros2_launch(launch_env(launch_bin, domain, tmp_path), 'oossim_ros', 'contact.launch.py',
                    'delay_ms:=20', 'duration:=0.3', 'seed:=3', f'bag_dir:={bag}')
    assert r.returncode == 0, r.stdout[-4000:]
    assert 'robot_plant finished' in r.stdout
    assert r.stdout.count('process has finished cleanly') == 6, r.stdout[-4000:]
    assert processes_in_domain(domain) == []
    # no shared memory left (a node's exit timer leaves its segments; the launch file
    # removes them once every node has ended). Named mutexes are left out: they are open
    # only for moments, so one of another graph on this machine looks unused too.
    left = [f for f in Path('/dev/shm').iterdir() if f.name.startswith('fastrtps_')
            and f.stat().st_mtime >= started]
    used = shm_clean.in_use()
    assert [f for f in left if str(f) not in used] == []
    ref = run_graph(['--delay-ms', '20', '--duration', '0.3', '--seed', '3', '--out',
                     tmp_path / 'run_sim'], dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id())))
    assert ref.returncode == 0, ref.stderr
    launched, reference = read_topics(bag), read_topics(tmp_path / 'run_sim')
    names = ['/' + x.name.lstrip('/') for x in loop.PER_STEP]
    for name in names:
        assert len(per_step(launched[name])) == 301, name
        assert per_step(launched[name]) == per_step(reference[name]), name
    for name in DISPLAY:
        assert [raw for _, _, raw in launched['/' + name]] == \
            [raw for _, _, raw in reference['/' + name]], name
    assert len(launched['/' + topics.HALL_MARKERS.name]) == 10


def test_ros2_launch_refuses_a_bad_argument_naming_it(launch_bin, tmp_path):
    """A value run_sim.sh refuses stops the launch before any node starts, naming it."""
    domain = next_domain_id()
    r = ros2_launch(launch_env(launch_bin, domain, tmp_path), 'oossim_ros',
                    'contact.launch.py', 'delay_ms:=-5', f'bag_dir:={tmp_path / "bad"}')
    assert r.returncode != 0
    assert "'delay_channel.delay_ms' = -5.0 is out of range" in r.stdout, r.stdout[-3000:]
    assert 'process started' not in r.stdout
    assert not (tmp_path / 'bad').exists()
