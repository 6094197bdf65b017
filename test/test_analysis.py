"""Bag-replay analysis (oossim_ros.analysis, oossim-analyze) on real graph runs with known
answers, plus unit tests of the pure helpers.

The graph runs start once per module, in the background, two at a time; each test waits
only for the bags it reads.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, next_domain_id, run_graph
from oossim_ros import loop
from oossim_ros.analysis import common, contacts, energy, fidelity
from oossim_ros.wire.bag_reader import read_bag
from oossim_ros.analysis.report import analyze_bag, compare_table, format_table, to_json
from oossim_ros.tools import analyze as cli

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
RUNS: dict[str, list[str]] = {
    'realtime': ['--timing', 'realtime', '--rate', '100', '--duration', '1'],
    'few_topics': ['--duration', '0.2', '--set', 'recorder.topics=/clock,ft_sensor/wrench'],
    'free_float': ['--scenario', 'free_float', '--duration', '0.5',
                   '--set', 'ft_sensor.noise_force_std=0.0',
                   '--set', 'ft_sensor.noise_torque_std=0.0'],
    # a known answer needs the near-ideal plant (the arm's lag and its damping by the
    # channel observer take ~16 % of the bounce: tests in test_energy_e2e)
    'zero_damping': ['--scenario', 'contact_carrier', '--duration', '1.0',
                     '--set', 'robot_plant.contact_damping=0.0'],
    # the contact lasts 0.30-0.53 s: 0.8 s covers it and the drift after it
    'delay_off': ['--duration', '0.8', '--delay-ms', '20', '--pc', 'off'],
    'delay_standard': ['--duration', '0.8', '--delay-ms', '20', '--pc', 'standard'],
}


class Sims:
    """Starts every run of RUNS in a background thread; ``bag(name)`` waits for one."""

    def __init__(self, base: Path):
        self.base = base
        self.futures: dict[str, Future] = {name: Future() for name in RUNS}
        self._results: dict[str, dict] = {}
        self._lock = threading.Lock()
        self.elapsed: dict[str, float] = {}      # wall time of each run (s)
        threading.Thread(target=self._all, daemon=True).start()

    def _one(self, name: str) -> None:
        out = self.base / name
        env = dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id()))
        t0 = time.monotonic()
        try:
            p = run_graph([*RUNS[name], '--out', out], env, 240)
            self.elapsed[name] = time.monotonic() - t0
            self.futures[name].set_result((p, out))
        except Exception as exc:  # noqa: BLE001 - reported by the test that needs it
            self.futures[name].set_exception(exc)

    def _all(self) -> None:
        # two at a time (2 cores): the 100 Hz realtime run beside the lightest lockstep one
        with ThreadPoolExecutor(2) as pool:
            for name in RUNS:
                pool.submit(self._one, name)

    def bag(self, name: str) -> Path:
        p, out = self.futures[name].result(timeout=300)
        assert p.returncode == 0, f'{name}: run_sim failed\n{p.stdout}\n{p.stderr}'
        assert p.stdout.strip().splitlines()[-1] == str(out)
        return out

    def result(self, name: str) -> dict:
        with self._lock:
            if name not in self._results:
                self._results[name] = analyze_bag(read_bag(self.bag(name)))
            return self._results[name]


@pytest.fixture(scope='module')
def sims(tmp_path_factory) -> Sims:
    return Sims(tmp_path_factory.mktemp('analysis'))


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'oossim_ros.tools.analyze', *args],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)


# --- pure helpers (no graph) ---------------------------------------------------------

def test_join_by_stamp_uses_first_of_repeated_stamps_and_common_stamps():
    s1 = np.array([0, 1, 1, 2, 3]) * 1000
    v1 = np.array([[0.0], [1.0], [99.0], [2.0], [3.0]])
    s2 = np.array([3, 2, 0]) * 1000
    v2 = np.array([[30.0], [20.0], [0.0]])
    s, (a, b) = common.join_arrays([s1, s2], [v1, v2])
    assert s.tolist() == [0, 2000, 3000]
    assert a[:, 0].tolist() == [0.0, 2.0, 3.0] and b[:, 0].tolist() == [0.0, 20.0, 30.0]
    s, (a,) = common.join_arrays([s1], [v1])
    assert a[:, 0].tolist() == [0.0, 1.0, 2.0, 3.0]      # the retry (99) is dropped


def test_event_detection_hysteresis_and_minimum_gap():
    t = np.arange(100) * 1e-3
    f = np.zeros(100)
    f[10:20] = 5.0
    f[15] = 0.8            # below on, above off: the event goes on
    f[23:30] = 5.0         # 3 ms after the first: merged (min gap 10 ms)
    f[60:70] = 5.0
    ev = contacts.detect_events(t, f, contacts.Thresholds(1.0, 0.5, 0.01))
    assert ev == [(10, 29), (60, 69)]
    assert contacts.detect_events(t, f, contacts.Thresholds(1.0, 0.5, 0.001)) == \
        [(10, 19), (23, 29), (60, 69)]


def test_kinetic_energy_uses_body_axes_and_com_twist():
    inertia = np.diag([1.0, 2.0, 3.0])
    q = np.array([[np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]])   # 90° about z
    tw = np.array([[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]])     # ω along world y = body +x
    tr, rot = energy.kinetic_energy(tw, q, 2.0, inertia)
    assert tr[0] == pytest.approx(1.0) and rot[0] == pytest.approx(0.5 * 1.0)
    # v_C = v_S + ω × (R r): spinning about z with the COM 1 m along body x (= world y)
    vc = fidelity.com_twist(np.array([[0.0, 0, 0, 0, 0, 2.0]]), q, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(vc[0, :3], [-2.0, 0.0, 0.0], atol=1e-12)


def test_cross_correlation_lag_recovers_a_known_shift():
    k = np.arange(600)
    ref = np.tanh((k - 200) / 30.0)
    sig = np.tanh((k - 217) / 30.0)                # 17 samples late
    assert fidelity.xcorr_lag(ref, sig, 50) == pytest.approx(17.0, abs=0.1)
    assert np.isnan(fidelity.xcorr_lag(np.ones(100), ref[:100], 10))


def test_analysis_modules_name_every_topic_from_topics_py():
    """No graph topic is spelled out in the analysis code: topics.py names them."""
    from oossim_ros.wire import topics
    names = {t.name.lstrip('/') for t in loop.recorded(servicer=True)}
    modules = sorted((ROOT / 'oossim_ros' / 'analysis').glob('*.py'))
    assert len(modules) > 10
    for path in modules:
        name, text = path.stem, path.read_text()
        literals = {x.lstrip('/') for x in re.findall(
            r"""['"](/[a-z_]+(?:/[a-z_]+)*|[a-z_]+(?:/[a-z_]+)+)['"]""", text)}
        assert not names & literals, (name, names & literals)


def test_record_fields_feed_the_energy_contact_and_plot_series(tmp_path):
    """Synthetic records, each field distinct: every figure reads the field it names."""
    from oossim_interfaces.msg import PlantRecord, SatelliteRecord, TdpaRecord
    from rclpy.serialization import serialize_message
    from oossim_ros.wire import topics
    from oossim_ros.wire.bag_writer import BagWriter
    t0, n = 1_700_000_000_000_000_000, 6
    beta = np.arange(6) * 0.1 + 0.05
    with BagWriter(tmp_path / 'b') as w:
        ch = {t: w.add_topic('/' + t.name, t.type)
              for t in (topics.SAT_RECORD, topics.TDPA_RECORD, topics.PLANT_RECORD)}
        for k in range(n):
            msgs = {topics.SAT_RECORD: SatelliteRecord(
                        kinetic_energy=1.0 + k, observed_energy=-0.1 * k,
                        dissipated_energy=0.01 * k, beta_translation=0.5, beta_rotation=0.25),
                    topics.TDPA_RECORD: TdpaRecord(
                        observed=-1.0 * k, dissipated=2.0 * k, passivity=k - 3.0,
                        channel=-0.5 * k, plant=0.25 * k, beta=(beta * k).tolist()),
                    topics.PLANT_RECORD: PlantRecord(
                        joint_position=[9.0] * 6, joint_velocity=[8.0] * 6, command_age=1e-3)}
            if k in (2, 3):
                msgs[topics.PLANT_RECORD].contact_wrench.force.y = 5.0 * k
            for t, m in msgs.items():
                m.header.stamp.nanosec = k * 1_000_000
                w.write(ch[t], serialize_message(m), t0 + k * 1_000_000, t0 + k * 1_000_000)
    r = analyze_bag(read_bag(tmp_path / 'b'))
    e = r['energy']
    assert e['integrator']['E_obs_end_J'] == pytest.approx(-0.5)
    assert e['integrator']['dissipated_end_J'] == pytest.approx(0.05)
    assert e['integrator']['min_E_obs_time_s'] == pytest.approx(0.005)
    assert (e['tdpa']['W_end_J'], e['tdpa']['E_d_end_J'], e['tdpa']['W_plus_E_d_end_J']) == \
        pytest.approx((-5.0, 10.0, 2.0))
    assert e['tdpa']['passivity_proof_J'] == -3.0 and not e['tdpa']['passive']
    assert (e['channel']['W_c_end_J'], e['channel']['W_p_end_J'], e['channel']['min_W_c_J']) \
        == pytest.approx((-2.5, 1.25, -2.5))
    assert 'energy.kinetic' in r['skipped']           # no satellite/twist
    c = r['contacts']
    assert c['source'] == '/robot/record' and c['count'] == 1
    assert c['peak_force_N'] == 15.0 and c['events'][0]['impulse_N_s'] == \
        pytest.approx([0.0, 0.025, 0.0])
    t, b = r['_series']['beta']
    np.testing.assert_array_equal(b, np.outer(np.arange(n), beta))
    np.testing.assert_array_equal(r['_series']['force.ground_truth'][1][:, 1],
                                  [0, 0, 10, 15, 0, 0])
    assert r['_series']['energy.H_recorded'][1].tolist() == [1.0, 2, 3, 4, 5, 6]


def test_summary_reads_steps_force_energy_and_diagnostics(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import WrenchStamped
    from oossim_interfaces.msg import SatelliteRecord
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from oossim_ros.wire import topics
    from oossim_ros.wire.bag_writer import BagWriter
    from oossim_ros.tools.summary import summarize
    t0, n = 1_700_000_000_000_000_000, 5
    with BagWriter(tmp_path / 'b') as w:
        ch = {t: w.add_topic('/' + t.name.lstrip('/'), t.type) for t in (
            topics.CLOCK, topics.FT_WRENCH, topics.SAT_RECORD, topics.DIAGNOSTICS)}
        for k in range(n):
            log = t0 + k * 1_000_000
            clock = Clock()
            clock.clock.nanosec = k * 1_000_000
            wrench = WrenchStamped()
            wrench.wrench.force.x, wrench.wrench.force.y = (3.0, 4.0) if k == 2 else \
                (float('nan') if k == 3 else 0.5, 0.0)
            sat = SatelliteRecord(kinetic_energy=0.25 * k + 1.0)
            diag = DiagnosticArray(status=[
                DiagnosticStatus(name='robot_plant', values=[
                    KeyValue(key='lockstep_retries', value=str(k)),
                    KeyValue(key='held_commands', value='7')]),
                DiagnosticStatus(name='robot_plant/timing', values=[
                    KeyValue(key='steps_per_wall_second', value=str(100 * k))])])
            for t, m in ((topics.CLOCK, clock), (topics.FT_WRENCH, wrench),
                         (topics.SAT_RECORD, sat), (topics.DIAGNOSTICS, diag)):
                w.write(ch[t], serialize_message(m), log, log)
    s = summarize(tmp_path / 'b')
    assert (s['steps'], s['lockstep_retries'], s['held_commands']) == (n - 1, n - 1, 7)
    assert s['steps_per_wall_second'] == 100 * (n - 1) and s['lockstep_misses'] == 0
    assert s['peak_contact_force'] == 5.0                  # the NaN force is left out
    assert (s['kinetic_energy_start'], s['kinetic_energy_end']) == (1.0, 2.0)
    assert s['diagnostics']['robot_plant'] == {'lockstep_retries': '4', 'held_commands': '7'}


def test_bag_metrics_contacts_are_the_runs_of_samples_above_1_N():
    """bag_metrics' thresholds for detect_events: every maximal run of |f| > 1 N is one
    contact (no hysteresis, no merging)."""
    from oossim_ros.tools import bag_metrics
    rng = np.random.default_rng(3)
    for _ in range(300):
        f = rng.choice([0.0, 0.5, 1.0, np.nextafter(1.0, 2.0), 1.5, 5.0],
                       size=int(rng.integers(1, 40)))
        runs, k = [], 0
        while k < len(f):
            if f[k] > 1.0:
                j = k
                while j + 1 < len(f) and f[j + 1] > 1.0:
                    j += 1
                runs.append((k, j))
                k = j
            k += 1
        t = np.arange(len(f)) * 1e-3
        assert contacts.detect_events(t, f, bag_metrics.CONTACT) == runs, f


# --- known answers from real runs ----------------------------------------------------

@pytest.mark.graph
def test_free_float_push_impulse_momentum_and_energy(sims):
    r = sims.result('free_float')
    c = r['contacts']
    assert c['source'] == '/robot/record' and c['count'] == 1
    ev = c['events'][0]
    assert ev['impulse_norm_N_s'] == pytest.approx(2.0, rel=0.01)          # 20 N for 0.1 s
    assert ev['impulse_N_s'][0] == pytest.approx(2.0, rel=0.01)
    assert ev['duration_s'] == pytest.approx(0.1, abs=1.5e-3)
    assert ev['peak_force_N'] == pytest.approx(20.0, rel=1e-6)
    m = r['_params']['satellite_dynamics']['mass']
    p = np.array(r['energy']['kinetic']['momentum_end_N_s'])
    assert p[0] == pytest.approx(ev['impulse_N_s'][0], rel=0.005)          # p = J
    assert np.linalg.norm(p[1:]) < 1e-3 * p[0]
    assert r['energy']['kinetic']['H_end_J'] == pytest.approx(p @ p / (2 * m), rel=1e-6)
    assert ev['kinetic_energy_before_J'] == pytest.approx(0.0, abs=1e-12)
    assert ev['speed_after_m_s'] == pytest.approx(2.0 / m, rel=0.005)
    assert ev['energy_ratio'] is None                   # from rest: no ratio
    # the recomputed H matches the satellite's own, to rounding
    assert r['energy']['kinetic']['vs_satellite_energy_max_abs_J'] < 1e-12


@pytest.mark.graph
def test_zero_delay_undamped_contact_conserves_energy(sims):
    r = sims.result('zero_damping')
    assert r['contacts']['count'] == 1
    ev = r['contacts']['events'][0]
    # Measured 0.99984 (seed 0): with the contact damping at 0 the bounce is elastic; what
    # remains is the servo's tracking lag, the FT noise and the explicit integrator, well
    # below 1 %. 3 % leaves room for seed/physics changes without hiding a damper (the
    # default 50 N·s/m gives 0.896) or an active loop (20 ms delay, no PC: 2.16).
    assert ev['energy_ratio'] == pytest.approx(1.0, abs=0.03)
    assert ev['restitution'] == pytest.approx(1.0, abs=0.02)
    assert r['energy']['tdpa']['passivity_proof_J'] >= 0.0     # no delay: W ≡ 0
    assert r['energy']['tdpa']['passive']


@pytest.mark.graph
def test_delay_without_controller_is_active_with_it_passive(sims):
    off, std = sims.result('delay_off'), sims.result('delay_standard')
    e_off = off['contacts']['events'][0]['energy_ratio']
    e_std = std['contacts']['events'][0]['energy_ratio']
    assert e_off > 1.0, e_off                                   # measured 2.60
    assert off['energy']['tdpa']['passivity_proof_J'] < 0.0    # measured −0.182 J
    assert not off['energy']['tdpa']['passive']
    assert e_std <= 1.0, e_std                                  # measured 0.860
    # W + E_d ≥ 0 up to floating-point rounding of the running sums (README: ~1e-21 J)
    assert std['energy']['tdpa']['passivity_proof_J'] >= -1e-12
    # the two-port energy equals W + E_d: Σ T·Fᵀ(v2 − v1)
    for r in (off, std):
        assert r['energy']['port']['robot_minus_satellite_J'] == pytest.approx(
            r['energy']['tdpa']['W_plus_E_d_end_J'], abs=1e-9)
    # without the controller the arm follows v1 ≈ 20 ms + its own ~5 ms late (measured 25.6)
    assert off['fidelity']['achieved']['lag_vs_v1_ms'] == pytest.approx(25.5, abs=3.0)
    table = compare_table([('off', off), ('standard', std)])
    lines = table.splitlines()
    assert len(lines) == 4 and lines[2].startswith('off') and lines[3].startswith('standard')


@pytest.mark.graph
def test_compare_cli_lists_both_bags(sims):
    a, b = sims.bag('delay_off'), sims.bag('delay_standard')
    p = run_cli(str(a), str(b), '--compare')
    assert p.returncode == 0, p.stderr
    comp = p.stdout.split('== comparison ==')[1].strip().splitlines()
    assert len(comp) == 4
    assert comp[2].split()[0] == 'delay_off' and comp[3].split()[0] == 'delay_standard'
    assert ' off ' in comp[2] and ' standard ' in comp[3]


@pytest.mark.graph
def test_realtime_timing_section(sims):
    r = sims.result('realtime')
    tm = r['timing']
    assert tm['mode'] == 'realtime' and tm['nominal_rate_hz'] == pytest.approx(100.0)
    assert 'latency' in tm, r['notes']
    lat = tm['latency']
    assert 0.0 < lat['p50_ms'] <= lat['p99_ms'] <= lat['max_ms']
    # the wall-clock timer can only fall behind: 94-98 Hz measured on an idle 2-core
    # machine, 84-93 Hz with the machine loaded 5-7x over by other jobs
    assert 70.0 <= tm['step_rate_hz'] <= 102.0
    assert tm['rates']['/clock']['mean_hz'] == tm['step_rate_hz']
    # one command per plant step at most; its mean rate over the receive times may exceed
    # the plant's slightly (the first command's latency shortens its span)
    cmd = tm['rates']['/tdpa/twist']
    assert cmd['messages'] <= tm['rates']['/clock']['messages'] and cmd['mean_hz'] >= 50.0
    # one latency sample per command; realtime inputs keep only the newest sample, so a
    # loaded machine skips steps (81 of ~95 once in CI): at least half must get through
    assert 0.5 * tm['rates']['/clock']['messages'] <= lat['samples'] <= cmd['messages']
    p1, p99 = tm['rates']['/clock']['period_p1_ms'], tm['rates']['/clock']['period_p99_ms']
    assert 0.0 < p1 <= 1000.0 / tm['step_rate_hz'] <= p99
    dl = tm['deadline_misses']
    assert isinstance(dl['held_commands'], int) and isinstance(dl['late_periods'], int)
    assert dl['total'] == dl['held_commands'] + dl['late_periods']
    assert '== timing (realtime) ==' in format_table(r)


# --- the CLI -------------------------------------------------------------------------

@pytest.mark.graph
def test_cli_json_and_plots(sims, tmp_path, capsys):
    bag = sims.bag('delay_standard')
    out_json, plots = tmp_path / 'figures.json', tmp_path / 'plots'
    assert cli.main([str(bag), '--json', str(out_json), '--plots', str(plots)]) == 0
    text = capsys.readouterr().out
    assert '== energy' in text and '== contacts (1 from /robot/record' in text
    doc = json.loads(out_json.read_text())
    ref = to_json(sims.result('delay_standard'))
    assert doc['energy']['tdpa']['passivity_proof_J'] == ref['energy']['tdpa']['passivity_proof_J']
    assert doc['contacts']['events'][0]['energy_ratio'] == pytest.approx(
        ref['contacts']['events'][0]['energy_ratio'])
    assert doc['fidelity']['command']['v2_minus_v1_rms_m_s'] > 0
    assert doc['timing']['lockstep']['steps'] == 800
    assert not any(k.startswith('_') for k in doc)
    names = sorted(p.name for p in plots.glob('*.png'))
    assert names == ['beta.png', 'energy.png', 'force.png', 'velocity.png']
    for p in plots.glob('*.png'):
        data = p.read_bytes()
        assert len(data) > 5000 and data[:8] == PNG_MAGIC


@pytest.mark.graph
def test_cli_missing_path_is_a_one_line_error(tmp_path):
    p = run_cli(str(tmp_path / 'nope'))
    assert p.returncode == 2 and p.stdout == ''
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('oossim-analyze: error: ')
    assert 'nope' in lines[0]
    (tmp_path / 'x.mcap').write_text('not a bag')
    p = run_cli(str(tmp_path / 'x.mcap'))
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    assert 'Traceback' not in p.stderr


@pytest.mark.graph
def test_cli_bag_with_few_topics_names_what_is_missing(sims, capsys):
    bag = sims.bag('few_topics')
    assert cli.main([str(bag)]) == 0
    out = capsys.readouterr().out
    notes = [line for line in out.splitlines() if line.startswith('note: ')]
    missing = next(line for line in notes if line.startswith('note: missing topics: '))
    for t in ('/satellite/twist', '/satellite/record', '/tdpa/record', '/robot/record',
              '/diagnostics'):
        assert t in missing
    assert '/ft_sensor/wrench' not in missing and '/clock' not in missing
    assert any('skipped energy.tdpa: missing /tdpa/record' in n for n in notes)
    assert any('skipped energy.integrator: missing /satellite/record' in n for n in notes)
    assert any('events from /ft_sensor/wrench' in n for n in notes)
    assert out.index('note: missing topics') < out.index('== run ==')
    assert re.search(r'^ +steps +200$', out, re.M)


def test_loop_delay_joins_the_plant_command_age_with_the_delay_output_age():
    """Step j applied the command of step j − age/T + 1; the loop delay there is the delay
    channel's output age at that command's step plus the age beyond one step."""
    from oossim_ros.analysis.timing import loop_delay_figures
    T = 1e-3
    steps = np.arange(1, 1001)
    age = np.where(steps % 10 == 0, 3 * T, T)             # 1 step in 10 arrives 2 late
    delay_stamps = np.arange(0, 1001) * 1_000_000
    out_age = np.full(1001, 0.020)
    r = loop_delay_figures(steps * 1_000_000, age, delay_stamps, np.full(1001, 0.020),
                           out_age, T)
    assert r['samples'] == 1000
    assert r['achieved_p50_ms'] == pytest.approx(20.0)
    assert r['exact_share'] == pytest.approx(0.9) and r['within_1ms_share'] == pytest.approx(0.9)
    assert r['command_age_p99_ms'] == pytest.approx(3.0)
    # a command whose step the delay record lacks is left out
    r = loop_delay_figures(steps * 1_000_000, age, delay_stamps[:500], np.full(500, 0.02),
                           out_age[:500], T)
    assert r['samples'] < 1000
