"""Faults through the real graph: a node killed mid-run, safety limits, bad messages."""

import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from bag_io import per_step, read_topics
from conftest import ROOT, next_domain_id
from oossim_ros.tools.processes import nodes_in_domain

pytestmark = pytest.mark.graph     # node graphs in processes of their own


def node_pid(domain: int, name: str) -> int | None:
    return next((pid for pid, n in nodes_in_domain(domain).items() if n == name), None)


def run_and_kill(tmp_path, victim: str, *args: str, duration: float = 2.5):
    domain = next_domain_id()
    bag = tmp_path / 'bag'
    proc = subprocess.Popen(['bash', str(ROOT / 'scripts/run_sim.sh'), '--duration',
                             str(duration), *args, '--out', str(bag)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, OOSSIM_DOMAIN_ID=str(domain)))
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and sum(f.stat().st_size for f in bag.glob('*.mcap')) < 2e5:
        time.sleep(0.1)
    pid = node_pid(domain, victim)
    assert pid, f'{victim} not found'
    os.kill(pid, signal.SIGKILL)
    out, err = proc.communicate(timeout=300)
    return proc.returncode, out, err, bag


def statuses(data):
    return [m.message for _, m, _ in data['/robot/status']]


def test_killed_node_gives_protective_stop_and_recorder_keeps_recording(tmp_path):
    rc, out, err, bag = run_and_kill(tmp_path, 'tdpa')
    assert rc == 1 and 'node tdpa died during the run' in err
    data = read_topics(bag)
    assert any(s.startswith('protective stop: stale command') for s in statuses(data))
    # the plant finished the run on its own clock (re-sent steps before the stop repeat stamps)
    clock = {m.clock.sec * 10**9 + m.clock.nanosec for _, m, _ in data['/clock']}
    assert len(clock) == 2501
    by_stamp = {m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec: m.twist.linear.x
                for _, m, _ in data['/robot/tcp_twist']}     # re-sent steps counted once
    stamps = np.array(sorted(by_stamp))
    v = np.array([by_stamp[t] for t in stamps])
    assert abs(v[-1]) < 1e-4                       # at rest at the end
    accel = np.abs(np.diff(v)) / np.diff(stamps)
    assert accel.max() < 0.5 * 1.5                 # stop_deceleration 0.5 m/s², no jump
    diag = [m for _, m, _ in data['/diagnostics'] if m.status[0].name == 'robot_plant'][-1]
    counters = {kv.key: kv.value for kv in diag.status[0].values}
    assert counters['protective_stops'] == '1'


def test_restart_on_failure_resumes_the_run(tmp_path):
    rc, out, err, bag = run_and_kill(tmp_path, 'delay_channel', '--restart-on-failure',
                                     duration=3.0)
    assert 'restarting delay_channel' in err
    data = read_topics(bag)
    st = statuses(data)
    stop = next(i for i, s in enumerate(st) if s.startswith('protective stop'))
    assert 'running' in st[stop + 1:], st
    diag = [m for _, m, _ in data['/diagnostics'] if m.status[0].name == 'robot_plant'][-1]
    counters = {kv.key: kv.value for kv in diag.status[0].values}
    assert counters['resumes'] == '1'
    # after the resume the loop is closed again: commands for the last steps were recorded
    cmd_stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                  for _, m, _ in data['/tdpa/twist']]
    assert max(cmd_stamps) >= 2.9e9


def test_safety_limit_stops_and_names_the_cause(run_sim):
    r = run_sim('--delay-ms', '50', '--pc', 'off', '--duration', '1.0',
                '--set', 'robot_plant.max_contact_force=100.0')
    assert r.returncode == 0, r.stderr
    data = read_topics(r.bag)
    st = statuses(data)
    assert any('safety limit: contact force' in s and 'above the limit 100 N' in s for s in st), st
    v = np.array([m.twist.linear.x for _, m, _ in data['/robot/tcp_twist']])
    assert abs(v[-1]) < 1e-4


def test_bad_messages_are_rejected_counted_and_never_integrated(tmp_path, run_sim):
    """NaN, Inf, absurd magnitudes, a wrong frame_id and old stamps injected on
    ft_sensor/wrench during a lockstep run: every one rejected and counted in diagnostics,
    and the loop's data identical to a clean run with the same seed."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rosgraph_msgs.msg import Clock
    from oossim_ros.ros.runtime import LOOP_QOS
    domain = next_domain_id()
    bag = tmp_path / 'dirty'
    proc = subprocess.Popen(['bash', str(ROOT / 'scripts/run_sim.sh'), '--duration', '1.5',
                             '--seed', '7', '--out', str(bag)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, OOSSIM_DOMAIN_ID=str(domain)))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    sent = 0
    try:
        node = rclpy.create_node('injector', context=ctx)
        pub = node.create_publisher(WrenchStamped, 'ft_sensor/wrench', LOOP_QOS)
        sim = [0.0]
        node.create_subscription(Clock, '/clock', lambda m: sim.__setitem__(
            0, m.clock.sec + 1e-9 * m.clock.nanosec), LOOP_QOS)
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        deadline = time.monotonic() + 90
        # well past the stamps used, and matched by the readers (satellite_dynamics, tdpa,
        # recorder): a message published before discovery completes is not delivered
        while time.monotonic() < deadline and (sim[0] < 0.3 or pub.get_subscription_count() < 3):
            ex.spin_once(timeout_sec=0.1)
        bad = [(float('nan'), 'world'), (float('inf'), 'world'), (1e12, 'world'),
               (5.0, 'ft_sensor'), (5.0, 'world')]      # the last: valid, but long past
        for i in range(20):
            value, frame = bad[i % len(bad)]
            m = WrenchStamped()
            m.header.frame_id = frame
            m.header.stamp.nanosec = 1_000_000 * (i % 3)      # steps 0..2: long past
            m.wrench.force.x = value
            pub.publish(m)
            sent += 1
            time.sleep(0.02)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    proc.communicate(timeout=300)
    assert proc.returncode == 0
    clean = run_sim('--duration', '1.5', '--seed', '7', name='clean')
    dirty, ref = read_topics(bag), read_topics(clean.bag)
    for topic in ('/satellite/twist', '/tdpa/twist', '/tdpa/record', '/robot/tcp_pose'):
        assert per_step(dirty[topic]) == per_step(ref[topic]), topic
    counts = {}
    for _, m, _ in dirty['/diagnostics']:
        if m.status[0].name in ('satellite_dynamics', 'tdpa'):
            counts[m.status[0].name] = {kv.key: int(kv.value) for kv in m.status[0].values}
    for node in ('satellite_dynamics', 'tdpa'):
        c = counts[node]
        assert c['rejected_invalid:ft_sensor/wrench'] == 12, c      # NaN, Inf, 1e12
        assert c['rejected_frame:ft_sensor/wrench'] == 4, c
        assert c['stale_inputs'] >= 4, c
    assert sent == 20


def test_tare_service_removes_the_sensor_bias(tmp_path):
    """A biased sensor (30 N along x) on a resting mock-up; ~/tare (std_srvs/Trigger)
    averages 50 samples and the measured contact force returns to zero."""
    import rclpy
    from std_srvs.srv import Trigger
    domain = next_domain_id()
    bag = tmp_path / 'bag'
    proc = subprocess.Popen(['bash', str(ROOT / 'scripts/run_sim.sh'), '--scenario', 'free_float',
                             '--duration', '1.0', '--set', 'robot_plant.push_schedule=[0, 0, 0, 0, 0, 0, 0, 0]',
                             '--set', 'ft_sensor.bias=[30.0, 0, 0, 0, 0, 0]',
                             '--set', 'ft_sensor.tare_samples=50', '--out', str(bag)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, OOSSIM_DOMAIN_ID=str(domain)))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node('tare_client', context=ctx)
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        client = node.create_client(Trigger, 'ft_sensor/tare')
        assert client.wait_for_service(timeout_sec=60)
        future = client.call_async(Trigger.Request())
        ex.spin_until_future_complete(future, timeout_sec=30)
        assert future.result().success and '50 samples' in future.result().message
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    proc.communicate(timeout=300)
    assert proc.returncode == 0
    data = read_topics(bag)
    fx = np.array([m.wrench.force.x for _, m, _ in data['/ft_sensor/wrench']])
    assert abs(fx[:3].mean() - 30.0) < 1.0          # biased before the tare
    assert abs(fx[-100:].mean()) < 0.2              # tared: only noise (0.2 N std) is left
    diag = [m for _, m, _ in data['/diagnostics'] if m.status[0].name == 'ft_sensor'][-1]
    assert {kv.key: kv.value for kv in diag.status[0].values}['tare_done'] == '1'


def test_recorder_killed_leaves_a_readable_bag_and_the_analysis_says_what_was_lost(tmp_path):
    import sys
    rc, out, err, bag = run_and_kill(tmp_path, 'recorder', duration=1.5)
    assert rc == 1 and 'node recorder died during the run' in err
    assert not (bag / 'metadata.yaml').exists()          # never closed
    r = subprocess.run([sys.executable, '-m', 'oossim_ros.tools.analyze', str(bag)],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert 'file truncated' in r.stdout and 'lost' in r.stdout
    from oossim_ros.wire.bag_reader import read_bag
    data = read_bag(bag)
    assert data.truncated and data.count('/clock') > 50
