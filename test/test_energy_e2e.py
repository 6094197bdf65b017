"""Energy behaviour through the full node graph: a stiff contact behind a 20 ms delay."""

import os
import subprocess

import pytest

from conftest import ROOT, next_domain_id
from oossim_ros.tools.bag_metrics import run_metrics


@pytest.fixture(scope='module')
def delayed_runs(tmp_path_factory):
    out = {}
    base = tmp_path_factory.mktemp('delayed')
    for mode in ('off', 'standard', 'optimal'):
        bag = base / mode
        r = subprocess.run(['bash', str(ROOT / 'scripts/run_sim.sh'), '--delay-ms', '20',
                            '--pc', mode, '--duration', '1.0', '--out', str(bag)],
                           capture_output=True, text=True, timeout=300,
                           env=dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id())))
        assert r.returncode == 0, r.stderr
        out[mode] = run_metrics(bag, 1e-3)
    return out


def test_without_controller_the_delay_creates_energy(delayed_runs):
    m = delayed_runs['off']
    assert len(m.energy_ratios) >= 1
    assert m.energy_ratios[0] > 1.2, m.energy_ratios
    assert m.min_passivity < -0.01


@pytest.mark.parametrize('mode', ['standard', 'optimal'])
def test_controller_keeps_the_contact_passive(delayed_runs, mode):
    m = delayed_runs[mode]
    assert m.energy_ratios and all(r <= 1.0 for r in m.energy_ratios), m.energy_ratios
    assert m.min_passivity >= -1e-9


def test_optimal_commands_closer_to_the_undelayed_twist(delayed_runs):
    assert delayed_runs['optimal'].rms_command_error < delayed_runs['standard'].rms_command_error
