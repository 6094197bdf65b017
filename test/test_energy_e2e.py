"""Energy behaviour through the full node graph: a stiff contact behind a 20 ms delay."""

import os

import pytest

from conftest import next_domain_id, run_graph
from oossim_ros.tools.bag_metrics import run_metrics

pytestmark = pytest.mark.graph     # node graphs in processes of their own


@pytest.fixture(scope='module')
def delayed_runs(tmp_path_factory):
    out = {}
    base = tmp_path_factory.mktemp('delayed')
    for mode, integrator in (('off', 'euler'), ('standard', 'euler'), ('optimal', 'euler'),
                             ('standard', 'passive')):
        bag = base / f'{mode}-{integrator}'
        r = run_graph(['--delay-ms', '20', '--pc', mode, '--integrator', integrator,
                       '--duration', '1.0', '--out', bag],
                      dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id())), 300)
        assert r.returncode == 0, r.stderr
        out[mode if integrator == 'euler' else f'{mode}+{integrator}'] = run_metrics(bag, 1e-3)
    return out


def test_without_controller_the_delay_creates_energy(delayed_runs):
    m = delayed_runs['off']
    assert len(m.energy_ratios) >= 1
    assert m.energy_ratios[0] > 1.2, m.energy_ratios
    assert m.min_passivity < -0.01


@pytest.mark.parametrize('mode', ['standard', 'optimal', 'standard+passive'])
def test_controller_keeps_the_contact_passive(delayed_runs, mode):
    m = delayed_runs[mode]
    assert m.energy_ratios and all(r <= 1.0 for r in m.energy_ratios), m.energy_ratios
    assert m.min_passivity >= -1e-9


def test_optimal_commands_closer_to_the_undelayed_twist(delayed_runs):
    assert delayed_runs['optimal'].rms_command_error < delayed_runs['standard'].rms_command_error


def test_channel_observer_removes_the_arm_lag_energy(tmp_path):
    """No delay, the arm: the plain delay-port TDPA sees nothing (W ≡ 0) while the arm's
    servo lag makes the bounce gain energy (W_c < 0); the channel observer (default)
    keeps it below 1 (measured 1.065 vs 0.864)."""
    metrics = {}
    for observer in ('delay', 'channel'):
        bag = tmp_path / observer
        r = run_graph(['--duration', '0.8', '--set', f'tdpa.observer={observer}', '--out', bag],
                      dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id())), 300)
        assert r.returncode == 0, r.stderr
        metrics[observer] = run_metrics(bag, 1e-3)
    plain, channel = metrics['delay'], metrics['channel']
    assert plain.energy_ratios[0] > 1.02 and plain.min_channel < -0.01
    assert plain.min_passivity == 0.0
    assert channel.energy_ratios and all(r <= 1.0 for r in channel.energy_ratios)
    assert channel.min_passivity >= -1e-9
    assert channel.min_channel > 0.2 * plain.min_channel     # the dip is a few % of it


def test_delay_models_through_the_graph(tmp_path):
    """Jitter, loss and a measurement-path delay: effective delays within their bounds,
    losses counted, the loop still runs every step."""
    import numpy as np
    from rclpy.serialization import deserialize_message
    from geometry_msgs.msg import WrenchStamped
    from oossim_interfaces.msg import DelayRecord
    from bag_io import per_step, read_topics
    bag = tmp_path / 'bag'
    r = run_graph(['--delay-ms', '10', '--jitter-ms', '4', '--loss', '0.1',
                   '--measurement-delay-ms', '3', '--duration', '0.5', '--out', bag],
                  dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id())), 300)
    assert r.returncode == 0, r.stderr
    data = read_topics(bag)

    def steps(topic, typ):      # one message per step (a lockstep re-send repeats a step)
        return [deserialize_message(raw, typ) for raw in per_step(data[topic])]
    rec = steps('/delay/record', DelayRecord)
    eff = np.array([[m.command_delay, m.measurement_delay] for m in rec])
    assert len(eff) == 501 and len(per_step(data['/delay/wrench'])) == 501
    # the configured delay (no variation), and no transport lag in lockstep
    assert all(m.requested_delay == pytest.approx(0.010) and m.transport_lag == 0.0
               for m in rec)
    assert eff[:, 0].min() >= 0.010 - 1e-12
    assert eff[:, 1].min() == pytest.approx(0.003) and eff[:, 1].max() == pytest.approx(0.003)
    assert eff[:, 0].max() > 0.014          # jitter and losses lengthen the delay
    diag = [m for _, m, _ in data['/diagnostics'] if m.status[0].name == 'delay_channel'][-1]
    counters = {kv.key: int(kv.value) for kv in diag.status[0].values}
    assert 20 <= counters['command_lost'] <= 80        # 10 % of 500
    # the satellite integrates the delayed wrench: stamps k carry the wrench of k − 3
    raw = np.array([m.wrench.force.x for m in steps('/ft_sensor/wrench', WrenchStamped)])
    delayed = np.array([m.wrench.force.x for m in steps('/delay/wrench', WrenchStamped)])
    np.testing.assert_array_equal(delayed[3:], raw[:-3])
