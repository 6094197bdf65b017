"""What keeps the bag complete: the recorder's matched-publisher report, which the plant
waits for before step 0, and the package's Fast DDS profile (50 ms writer heartbeat)."""

import os
import shutil
import signal
import subprocess
import time

import pytest
import yaml

from bag_io import read_topics
from conftest import next_domain_id

pytestmark = pytest.mark.graph     # node graphs in processes of their own


def test_the_fastdds_profile_is_used_unless_the_user_names_one(monkeypatch):
    from oossim_ros.ros import runtime
    for v in runtime.PROFILE_VARIABLES:     # recorded, so both are restored afterwards
        monkeypatch.setenv(v, '')
        monkeypatch.delenv(v)
    runtime.use_fastdds_profile()
    path = os.environ['FASTRTPS_DEFAULT_PROFILES_FILE']
    assert path == str(runtime.FASTDDS_PROFILE)
    text = runtime.FASTDDS_PROFILE.read_text()
    assert '<heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>' in text
    assert 'is_default_profile="true"' in text
    monkeypatch.delenv('FASTRTPS_DEFAULT_PROFILES_FILE')
    monkeypatch.setenv('FASTDDS_DEFAULT_PROFILES_FILE', '/somewhere/mine.xml')
    runtime.use_fastdds_profile()
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in os.environ


def test_recorder_reports_the_writers_it_has_matched(tmp_path):
    """A real recorder process: its latched recorder/matched report counts a reliable
    writer on satellite/twist once matched, and never the best-effort writer on
    satellite/pose (which its reliable reader cannot match)."""
    import rclpy
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    from oossim_ros import loop
    from oossim_ros.wire import topics
    from oossim_ros.ros.runtime import LOOP_QOS, qos_for
    exe = shutil.which('recorder')
    assert exe, 'recorder executable not installed'
    domain = next_domain_id()
    bag = tmp_path / 'bag'
    rec = subprocess.Popen([exe, '--ros-args', '-p', f'bag_dir:={bag}'],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    reports = []
    try:
        node = rclpy.create_node('probe', context=ctx)
        node.create_subscription(String, topics.RECORDER_MATCHED.name,
                                 lambda m: reports.append(yaml.safe_load(m.data)),
                                 qos_for(topics.RECORDER_MATCHED))
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(node)

        def spin_until(cond, seconds=30.0):
            end = time.monotonic() + seconds
            while time.monotonic() < end and not cond():
                ex.spin_once(timeout_sec=0.05)
            return cond()

        assert spin_until(lambda: reports), 'no report from the recorder'
        assert reports[-1]['satellite/twist'] == 0
        assert set(reports[-1]) == {t.name for t in loop.ALL}
        node.create_publisher(TwistStamped, 'satellite/twist', LOOP_QOS)
        node.create_publisher(PoseStamped, 'satellite/pose',
                              QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        assert spin_until(lambda: reports[-1]['satellite/twist'] == 1), reports[-1]
        spin_until(lambda: False, 0.5)         # time to (wrongly) count the other one
        assert reports[-1]['satellite/pose'] == 0
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
        rec.send_signal(signal.SIGINT)
        out, err = rec.communicate(timeout=30)
    assert rec.returncode == 0, err
    assert (bag / 'metadata.yaml').is_file()


@pytest.fixture(scope='module')
def short_run(tmp_path_factory):
    from conftest import run_graph, SimRun
    bag = tmp_path_factory.mktemp('rec') / 'bag'
    env = dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id()))
    return SimRun(run_graph(['--duration', '0.3', '--seed', '5', '--out', bag], env), bag)


def test_every_node_exits_with_everything_acknowledged(short_run):
    """With the 50 ms heartbeat every subscriber acknowledges a node's last samples well
    within the 2 s a node waits at exit (Fast DDS's default 3 s period would overrun it)."""
    assert short_run.returncode == 0, short_run.stderr
    logs = sorted((short_run.bag / 'logs').glob('*.log'))
    assert len(logs) == 6
    for log in logs:
        assert 'not acknowledged' not in log.read_text(), log.name
    data = read_topics(short_run.bag)
    assert len(data['/clock']) >= 301 and len(data['/tdpa/twist']) >= 301


def test_writers_the_recorder_cannot_match_do_not_hold_the_start(tmp_path):
    """A best-effort writer and one of another type on recorded topics, there before the
    graph starts and through the whole run: the plant does not wait for the recorder to
    match them (it would stop at startup_timeout, exit 3), and the run's data is
    complete."""
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    from conftest import start_graph, wait_graph
    from oossim_ros.ros.middleware import shm_clean
    domain = next_domain_id()
    bag = tmp_path / 'bag'
    since = time.time() - 1
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node('foreign', context=ctx)
        node.create_publisher(TwistStamped, 'satellite/twist',
                              QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        node.create_publisher(String, 'tdpa/record', 10)
        r = wait_graph(start_graph(['--duration', '0.5', '--out', bag, '--set',
                                    'robot_plant.startup_timeout=20'],
                                   dict(os.environ, OOSSIM_DOMAIN_ID=str(domain))), 120)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
        # the graph's port files this participant still held when the graph exited
        shm_clean.clean(since)
    assert r.returncode == 0, r.stderr
    data = read_topics(bag)
    assert len(data['/satellite/twist']) >= 501 and len(data['/robot/tcp_pose']) >= 501
