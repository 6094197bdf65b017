"""Structural Deformation Ratio: the pure computation on an ideal plant, and the real graph
with and without a 20 ms command delay."""

from __future__ import annotations

import json
import math
import os
import subprocess

import numpy as np
import pytest
import yaml

from conftest import ROOT, next_domain_id, start_graph, wait_graph
from oossim_ros.wire.bag_reader import read_bag
from oossim_ros.analysis.sdr import (DURATIONS, SdrInputs, analyze_sdr, compute_sdr,
                                     schedule_duration, sdr_schedule)
from oossim_ros.blocks.robot.pushes import PushSchedule
from oossim_ros.blocks.rotation import exp, to_matrix
from oossim_ros.tools import sdr_experiment

pytestmark = pytest.mark.graph     # node graphs in processes of their own

T = 1e-3
MASS = 100.0
INERTIA = np.diag([6.0, 8.0, 10.0])          # anisotropic: I_world is not diagonal below
SAT_QUAT = exp(np.array([0.3, -0.2, 0.5]))    # fixed attitudes of satellite and mock-up
TCP_QUAT = exp(np.array([-0.4, 0.1, 0.2]))
COM = np.array([0.0, 0.0, -0.3])


def ideal_inputs(linear_scale=(1.0, 1.0, 1.0)) -> SdrInputs:
    """An ideal plant: v1 integrates the exact impulses (world-axes inertia at a fixed
    attitude); the robot renders v1 one step later, its linear part scaled per axis."""
    flat = sdr_schedule()
    sched = PushSchedule(flat, 'half_sine')
    n = int(round(schedule_duration(flat) / T)) + 1
    wrench = np.zeros((n, 6))
    for k in range(1, n):                       # sample k: mean over [(k−1)T, kT]
        wrench[k] = sched.mean_over((k - 1) * T, T)
    r = to_matrix(SAT_QUAT)
    m_inv = np.zeros((6, 6))
    m_inv[:3, :3] = np.eye(3) / MASS
    m_inv[3:, 3:] = np.linalg.inv(r @ INERTIA @ r.T)
    v1 = np.cumsum(T * wrench @ m_inv.T, axis=0)
    com_twist = np.vstack((v1[:1], v1[:-1]))    # rendered one step later
    com_twist[:, :3] *= np.asarray(linear_scale)
    r_w = to_matrix(TCP_QUAT) @ COM
    tcp = com_twist.copy()
    tcp[:, :3] -= np.cross(com_twist[:, 3:], r_w)    # v_S = v_C − ω × R·r_com
    return SdrInputs(period=T, mass=MASS, inertia_body=INERTIA, mockup_com=COM,
                     pulses=sched.pulses, wrench=wrench, tcp_twist=tcp,
                     tcp_quat=np.tile(TCP_QUAT, (n, 1)), sat_twist=v1,
                     sat_quat=np.tile(SAT_QUAT, (n, 1)))


# --- the pure part ------------------------------------------------------------------------
def test_ideal_plant_gives_sdr_one_everywhere():
    res = compute_sdr(ideal_inputs())
    assert len(res.pulses) == 18
    for p in res.pulses:
        assert p.sdr_robot == pytest.approx(1.0, abs=1e-12), (p.duration, p.axis)
        assert p.sdr_satellite == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(p.robot, p.ideal, rtol=1e-10, atol=1e-15)
        # the COM does not move under a pure torque (the sensor point does: ω × R·r_com)
        other = p.robot_delta6[3:] if p.kind == 'force' else p.robot_delta6[:3]
        np.testing.assert_allclose(other, 0.0, atol=1e-15)
    assert len(res.ellipsoids) == 6             # 3 durations × force / torque
    for e in res.ellipsoids:
        np.testing.assert_allclose(e.sigma, 1.0, atol=1e-10)


def test_a_pulse_with_a_sample_missing_is_skipped_and_named():
    """A lost sample (NaN row on the grid) of v1 at one pulse's start, of the wrench
    inside another: both pulses are left out, each with the series it lacks; the rest
    are exact."""
    inp = ideal_inputs()
    k0 = int(round(inp.pulses[0][0] / T))
    inp.sat_twist[k0] = np.nan
    start, eps, _ = inp.pulses[3]
    inp.wrench[int(round((start + eps / 2) / T))] = np.nan
    res = compute_sdr(inp)
    assert [p.index for p in res.pulses] == [i for i in range(18) if i not in (0, 3)]
    assert [(i, why.split(' at ')[0]) for i, _, why in res.skipped] == [
        (0, 'no sample of satellite/twist'), (3, 'no sample of robot/record')]
    assert all(p.sdr_robot == pytest.approx(1.0, abs=1e-12) for p in res.pulses)
    assert 'pulse 0 (t = ' in res.table() and res.to_json()['skipped'][1]['index'] == 3


def test_halved_y_response_gives_sdr_two_and_a_flat_ellipsoid():
    res = compute_sdr(ideal_inputs(linear_scale=(1.0, 0.5, 1.0)))
    for p in res.pulses:
        want = 2.0 if (p.kind, p.axis[1]) == ('force', 'y') else 1.0
        assert p.sdr_robot == pytest.approx(want, abs=1e-10), (p.duration, p.kind, p.axis)
        assert p.sdr_satellite == pytest.approx(1.0, abs=1e-12)
    for e in res.ellipsoids:
        if e.kind == 'torque':
            np.testing.assert_allclose(e.sigma, 1.0, atol=1e-10)
            continue
        np.testing.assert_allclose(e.sigma, [1.0, 1.0, 0.5], atol=1e-10)
        np.testing.assert_allclose(np.abs(e.axes[:, 2]), [0.0, 1.0, 0.0], atol=1e-10)
        assert e.sdr[2] == pytest.approx(2.0, abs=1e-10)


def test_no_half_sine_pushes_gives_none():
    class Bag:   # only what analyze_sdr reads before it decides
        plant = {'push_profile': 'constant', 'push_schedule': [0.1, 0.1, 20, 0, 0, 0, 0, 0]}
        metadata = {'oossim': {'run_parameters': yaml.safe_dump(
            {'robot_plant': {'ros__parameters': plant}})}}
    assert analyze_sdr(Bag()) is None


def test_config_schedule_is_the_generators():
    doc = yaml.safe_load((ROOT / 'config' / 'sdr.yaml').read_text())
    plant = doc['robot_plant']['ros__parameters']
    assert plant['push_schedule'] == sdr_schedule()
    assert plant['push_profile'] == 'half_sine'
    assert plant['duration'] == schedule_duration(sdr_schedule())
    assert plant['contact_enabled'] is False
    pulses = np.reshape(plant['push_schedule'], (-1, 8))
    assert sorted(set(pulses[:, 1])) == list(DURATIONS)
    for axis in range(6):                         # every axis at every duration
        assert sorted(pulses[pulses[:, 2 + axis] != 0, 1]) == list(DURATIONS)


def test_print_schedule_is_the_config_block(capsys):
    assert sdr_experiment.main(['--print-schedule']) == 0
    block = yaml.safe_load(capsys.readouterr().out)
    assert block['push_schedule'] == sdr_schedule()
    assert block['duration'] == schedule_duration(sdr_schedule())


# --- through the graph ------------------------------------------------------------------------
SHORT = ('[0.2, 0.005, 40, 0, 0, 0, 0, 0, 0.35, 0.051, 40, 0, 0, 0, 0, 0]', '0.5')
ENDS = sdr_schedule(durations=(0.005, 0.051))     # the 5 and 51 ms pulses, every axis
# the near-ideal plant (its lag is one step: the plain delay-port TDPA): known answers
CARRIER = ['--set', 'robot_plant.plant=carrier', '--set', 'tdpa.observer=delay']
RUNS = {
    'zero': ['--scenario', 'sdr', *CARRIER],
    # the default plant, the KR-120-class arm: its servo lag deforms the short pulses
    'arm': ['--scenario', 'sdr', '--set', f'robot_plant.push_schedule={ENDS}',
            '--set', f'robot_plant.duration={schedule_duration(ENDS)}'],
    'delay_off': ['--scenario', 'sdr', *CARRIER, '--delay-ms', '20', '--pc', 'off',
                  '--set', f'robot_plant.push_schedule={ENDS}',
                  '--set', f'robot_plant.duration={schedule_duration(ENDS)}'],
    # standard TDPA, short: one 5 ms and one 51 ms force pulse along x
    'delay_std': ['--scenario', 'sdr', *CARRIER, '--delay-ms', '20',
                  '--set', f'robot_plant.push_schedule={SHORT[0]}',
                  '--set', f'robot_plant.duration={SHORT[1]}'],
}


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """The runs in parallel (own ROS domain each); {name: BagData}."""
    base = tmp_path_factory.mktemp('sdr')
    # bring the venv up to date once, so that the parallel runs do not all reinstall
    subprocess.run(['bash', '-c', f'. {ROOT}/scripts/venv.sh'], check=True)
    procs = {}
    for name, args in RUNS.items():
        env = dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id()))
        procs[name] = start_graph([*args, '--out', base / name], env)
    out = {}
    for name, p in procs.items():
        r = wait_graph(p, 300)
        assert r.returncode == 0, f'{name}: {r.stderr}'
        out[name] = read_bag(r.stdout.strip().splitlines()[-1])
    return out


@pytest.fixture(scope='module')
def results(bags):
    return {name: analyze_sdr(bag) for name, bag in bags.items()}


def by_duration(res, eps: float, kind: str | None = None) -> list:
    return [p for p in res.pulses if abs(p.duration - eps) < 1e-9
            and (kind is None or p.kind == kind)]


def test_zero_delay_satellite_renders_the_ideal_impulse(results):
    res = results['zero']
    assert not res.skipped, res.skipped       # a lossy bag: which samples are missing
    assert len(res.pulses) == 18
    for p in res.pulses:   # euler: Δv1 = T·M⁻¹·Σ F_measured; FT noise 0.01 N, 0.001 N·m
        assert abs(p.sdr_satellite - 1.0) < 1e-3, (p.duration, p.kind, p.axis,
                                                   p.sdr_satellite)


def test_arm_deforms_the_short_pulses(results):
    """The arm (servo lag ~10 ms) has not followed a 5 ms force pulse when it ends
    (measured SDR 1.8-2.3) while the satellite renders it exactly."""
    res = results['arm']
    for p in by_duration(res, 0.005, 'force'):
        assert p.sdr_robot > 1.5, (p.axis, p.sdr_robot)
    for p in res.pulses:
        assert abs(p.sdr_satellite - 1.0) < 1e-3


def test_zero_delay_robot_follows_the_long_pulses(results):
    """Carrier plant. 51 ms: the robot renders one step late; that latency alone costs
    (1 − cos(πT/ε))/2 ≈ 1e-3 of Δv at the robot sample (the pulse's last step); 1 % leaves
    room for the servo's own lag. The short pulses show the latency (10 % at 5 ms)."""
    res = results['zero']
    for p in by_duration(res, 0.051):
        assert abs(p.sdr_robot - 1.0) < 0.01, (p.kind, p.axis, p.sdr_robot)
    for p in by_duration(res, 0.005):
        assert 1.0 < p.sdr_robot < 1.2, (p.kind, p.axis, p.sdr_robot)
    for e in res.ellipsoids:
        if abs(e.duration - 0.051) < 1e-9:
            np.testing.assert_allclose(e.sigma, 1.0, atol=0.01)


def test_zero_delay_com_stays_put_under_torque(results):
    """Torque about the COM: the mock-up COM keeps its velocity (< 2 % of what the sensor
    point shows, |Δω|·|r_com|); the robot COM twist is reconstructed correctly."""
    for p in by_duration(results['zero'], 0.051, 'torque') + by_duration(
            results['zero'], 0.005, 'torque'):
        lever = np.linalg.norm(p.robot) * np.linalg.norm(COM)
        assert np.linalg.norm(p.robot_delta6[:3]) < 0.02 * lever, (p.duration, p.axis)


def test_delay_without_controller_deforms_the_short_pulses(results):
    """20 ms, no passivity controller: when a 5 ms pulse ends the command has not moved
    yet (what the robot shows is its servo yielding to the push); a 51 ms pulse is two
    thirds rendered (v1 of 20 ms earlier: (1 − cos(π·31/51))/2 ≈ 0.67)."""
    res = results['delay_off']
    long = {(p.kind, p.axis[1]): p.sdr_robot for p in by_duration(res, 0.051)}
    for p in by_duration(res, 0.005):
        assert p.sdr_robot > 1.5, (p.kind, p.axis, p.sdr_robot)
        assert p.sdr_robot > long[(p.kind, p.axis[1])], (p.kind, p.axis)
    for key, s in long.items():
        assert 1.2 < s < 2.0, (key, s)
    for p in res.pulses:
        assert abs(p.sdr_satellite - 1.0) < 1e-3     # the admittance is not delayed


def test_standard_tdpa_hides_the_delay_from_the_first_sample(bags):
    """With the standard TDPA the 20 ms delay is invisible at the first robot sample (the
    damper makes v2 = v1 along the force while it acts), but the velocity is withdrawn
    once the force ends, until the delayed command arrives: 10 steps later the SDR of the
    5 ms pulse is large."""
    first = analyze_sdr(bags['delay_std'])
    later = analyze_sdr(bags['delay_std'], settle_steps=10)
    short, long = (by_duration(first, eps)[0] for eps in (0.005, 0.051))
    assert short.sdr_robot < 1.2 and abs(long.sdr_robot - 1.0) < 0.05
    assert by_duration(later, 0.005)[0].sdr_robot > 1.5
    assert later.pulses[0].samples[2] == first.pulses[0].samples[2] + 10


def test_tool_prints_the_table_and_writes_plots(bags, tmp_path, capsys):
    js = tmp_path / 'sdr.json'
    assert sdr_experiment.main(['--bag', str(bags['zero'].path), '--plots',
                                str(tmp_path / 'plots'), '--json', str(js)]) == 0
    table = capsys.readouterr().out
    assert '| 51 | f+x |' in table and 'Deformation ellipsoid' in table
    pngs = sorted((tmp_path / 'plots').glob('*.png'))
    assert len(pngs) == 2
    assert all(p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' for p in pngs)
    doc = json.loads(js.read_text())
    assert len(doc['pulses']) == 18 and len(doc['ellipsoids']) == 6
    assert all(math.isfinite(p['sdr_robot']) for p in doc['pulses'])
