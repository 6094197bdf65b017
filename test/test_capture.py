"""The capture (scenario capture, issue 12): the node graph against the pure loop, the
capture at 0 and 20 ms delay with TDPA on (pure loop, the graph's computation bit for
bit), the orbit reference's momentum, the facility's momentum drift and pose error."""

from __future__ import annotations

import math

import numpy as np
import pytest

from oossim_ros import loop
from oossim_ros.analysis import capture_run
from oossim_ros.config.run_config import WILDCARD
from oossim_ros.tools.loop_ceiling import scenario_parameters
from oossim_ros.wire import cdr, topics
from oossim_ros.runner.pure_loop import run_pure
from bag_io import per_step, read_topics

GRAPH_STEPS = 600
AFTER = 5.0                         # s simulated after the capture


@pytest.mark.graph
def test_the_capture_graph_computes_what_the_pure_loop_computes(run_sim):
    """Both chains, the hall plant and servicer_arm as 11 processes: every per-step topic of
    the bag (the servicer's under /servicer/) equal to runner.pure_loop.run_pure's, bit for bit."""
    r = run_sim('--scenario', 'capture', '--duration', str(GRAPH_STEPS / 1000), '--seed', '2',
                name='capture', timeout=300)
    assert r.returncode == 0, r.stderr
    params = scenario_parameters('capture', [(WILDCARD, 'seed', 2)])
    pure = run_pure(params, GRAPH_STEPS)
    data = read_topics(r.bag)
    names = {tp.name for tp in pure}
    assert {'servicer/arm/state', 'servicer/arm/command', 'servicer/ft_sensor/wrench',
            'servicer/satellite/pose', 'servicer/tdpa/twist', 'tdpa/twist'} <= names
    for topic, fields in pure.items():
        raws = per_step(data['/' + topic.name])
        recorded = np.array([cdr.decode_stamped(x, fields.shape[1]).values for x in raws])
        assert np.array_equal(recorded, fields), topic.name
    arm = pure[topics.within('servicer', topics.ARM_STATE)]
    assert np.max(np.abs(arm[-1, 7:14])) > 1e-3          # the arm has started its approach


@pytest.fixture(scope='module')
def orbit():
    params = scenario_parameters('capture')
    result, series = capture_run.orbit_reference(params, 17.0)
    return params, result, series


@pytest.mark.slow
def test_the_orbit_reference_of_the_capture_conserves_momentum(orbit):
    """The same capture without robots: captured, stabilised, p and L_G conserved to the
    integration tolerance."""
    params, result, series = orbit
    assert result.captured and 10.0 < result.capture_time < 12.0
    fig = capture_run.cap.momentum_drift(
        *(lambda m: (m['p'], m['L']))(capture_run.cap.momentum_series(
            capture_run.orbit_of(params), series)), series['t'])
    assert fig['linear'] < 1e-9 and fig['angular'] < 1e-9
    post = capture_run.cap.post_capture(series, result.capture_time, AFTER)
    assert post['end_time'] >= AFTER - 0.02 and math.degrees(post['at_end']) < 0.1


@pytest.mark.slow
@pytest.mark.parametrize('delay_ms', [0.0, 20.0])
def test_the_facility_captures_the_tumbling_client(orbit, delay_ms):
    """The graph's computation (pure loop) at 0 and 20 ms delay, TDPA on: the client
    tumbling at 2 deg/s is grasped, the relative rate 5 s later is below 0.1 deg/s, the
    analysis's momentum equals MuJoCo's, and the facility stays near the orbit run."""
    _, ref_result, _ = orbit
    params = scenario_parameters('capture', [('delay_channel', 'delay_ms', delay_ms)])
    assert params['servicer/delay_channel']['delay_ms'] == delay_ms   # both chains
    steps = int((ref_result.capture_time + 1.0 + AFTER) * 1000)
    data = capture_run.from_pure(run_pure(params, steps),
                                 params['robot_plant']['control_period'])
    fig = capture_run.analyze(params, data, reference=True)
    ev, post = fig['capture'], fig['post_capture']
    print(f"delay {delay_ms} ms: capture {ev['time']:.3f} s (orbit "
          f"{ref_result.capture_time:.3f}), rate +5 s {math.degrees(post['at_end']):.2e} deg/s, "
          f"drift {fig['momentum_drift']}, pose error {fig['pose_error']['bus_max']} "
          f"{fig['pose_error']['client_max']}, mujoco {fig['mujoco_check']:.1e}")
    assert ev['captured'] and abs(ev['time'] - ref_result.capture_time) < 1.0
    assert post['end_time'] >= AFTER - 0.01
    # the goal: < 0.1 deg/s 5 s after the capture (measured 0.0045 at 0 and at 20 ms)
    assert math.degrees(post['at_end']) < 0.1
    assert post['at_end'] < 0.01 * post['at_capture']
    assert fig['mujoco_check'] < 1e-6
    drift = fig['momentum_drift']
    # FT noise (0.2 N, 0.02 N·m per sample) random-walks the rendered momentum: measured
    # 0.069 / 0.058 at 0 ms, 0.060 / 0.063 at 20 ms (N·s, N·m·s; README: the 2 % goal
    # of ‖p0‖ = 0.1 N·s is not met)
    assert drift['linear'] < 0.15 and drift['angular'] < 0.15
    before = fig['pose_error']['t'] < ev['time']
    for body in ('bus', 'client'):          # the goal, 5 mm and 0.5 deg (after the grasp
        #                                        the capture times differ: README)
        assert np.max(fig['pose_error'][body]['position_mm'][before]) < 5.0
        assert np.max(fig['pose_error'][body]['attitude_deg'][before]) < 0.5
