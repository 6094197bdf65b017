"""The closed telepresence loop, pure and lockstep at T = 1 ms (blocks.telepresence): the
issue's goals as reached in it. Each test prints its figures (run with -s)."""

import numpy as np
import pytest

from oossim_ros.blocks.telepresence.bilateral_loop import FIELDS, loop
from oossim_ros.blocks.telepresence.sweeps import (delay_threshold, oscillation, push,
                                                   stability_map)

ROUND_TRIPS = (0, 100, 300, 560, 700, 1000)
LINKS = {'clean': {}, 'jitter 20 ms, 20 % burst loss': dict(jitter_ms=20.0, loss=0.2,
                                                             burst=10.0)}


@pytest.mark.parametrize('link', LINKS)
def test_both_ends_passive_across_delay_and_loss(link):
    """The arm pushes 2 cm into a 20 kN/m wall: W_master, W_slave ≥ −1e-9 J at every step
    for every round trip, the contact settles (no oscillation in the last third) and its
    peak force stays that of the first touch (≤ 14 N; without the controllers: ~950 N)."""
    for rt in ROUND_TRIPS:
        r = push(rt, duration=5.0, depth=0.02, seed=4, **LINKS[link])
        wm, ws = r.w_master.min(), r.w_slave.min()
        peak = np.abs(r.fxe).max()
        print(f'{link}, round trip {rt} ms: min W_master {wm:.1e} J, min W_slave {ws:.1e} J, '
              f'peak contact {peak:.1f} N, oscillation {oscillation(r) * 1e3:.2f} mm/s')
        assert wm >= -1e-9 and ws >= -1e-9
        assert oscillation(r) < 1e-3 and peak < 14.0
        assert r.fxe[-1] < -0.1                         # still in contact


def test_without_controllers_it_diverges_above_a_delay_threshold():
    """pc_mode 'off': at 560 ms the push bounces at ~0.3 m/s between the device's force
    limit and the wall, ~950 N peaks, and the observers show the energy the delay made
    (W_slave ≈ −46 J). The threshold (bisection to 1 ms, 1 kN/m wall, no set-point lag):
    7 ms; stable at half of it, and stable with the controllers above it."""
    r = push(560, duration=5.0, depth=0.02, pc_mode='off')
    print(f'off, 560 ms: oscillation {oscillation(r):.3f} m/s, peak {np.abs(r.fxe).max():.0f} N,'
          f' min W_slave {r.w_slave.min():.1f} J')
    assert oscillation(r) > 0.1 and np.abs(r.fxe).max() > 500 and r.w_slave.min() < -10
    threshold = delay_threshold(wall_stiffness=1000.0, lag=0.0)
    print(f'threshold without controllers (1 kN/m, lag 0): {threshold} ms')
    assert threshold == pytest.approx(7.03, abs=0.01)
    below = push(threshold / 2, wall_stiffness=1000.0, lag=0.0, pc_mode='off', duration=4.0)
    assert oscillation(below) < 1e-3
    with_pc = push(threshold + 10.0, wall_stiffness=1000.0, lag=0.0, duration=4.0)
    assert oscillation(with_pc) < 1e-3


def _wander(drift: bool, seed: int = 1) -> float:
    """60 s of free motion at 600 ms round trip over a geostationary-like link (20 ms
    jitter, ±50 ms delay variation, 5 % loss in bursts of 5): reaches to random targets
    every 2 s, the last 11 s held at the origin. The drift: the mean tool-minus-device
    position over the last 2 s (the arm's lateral mode still rings, τ ≈ 3 s, and the tool
    follows it 300 ms later: a difference that averages out, not drift)."""
    lp = loop(600.0, jitter_ms=20.0, variation_ms=50.0, loss=0.05, burst=5.0, seed=seed,
              tool={'environment': 'free'}, tdpa={'drift_compensation': drift})
    rng = np.random.default_rng(seed)
    events = [(0.5 + 2 * i, {'target': tuple(rng.uniform(-0.04, 0.04, 3) * (1, 1, 0.5)),
                             'duration': 1.5}) for i in range(24)]
    events.append((49.0, {'target': (0.0, 0.0, 0.0), 'duration': 1.5}))
    r = lp.run(60.0, events)
    tail = slice(len(r.t) - 2000, None)
    d = [np.mean(r[t][tail] - r[m][tail]) for t, m in (('xt', 'xm'), ('yt', 'ym'), ('zt', 'zm'))]
    return float(np.linalg.norm(d))


def test_drift_after_60_s_of_free_motion_compensated():
    """Goal ≤ 10 mm: reached 0.074 mm."""
    drift = _wander(True)
    print(f'drift after 60 s at 600 ms, compensated: {drift * 1e3:.3f} mm')
    assert drift < 0.08e-3


def test_drift_after_60_s_of_free_motion_uncompensated():
    """The same run without the compensation: the link's variation, jitter and losses leave
    11.2 mm (the held velocities of lost or overtaken packets are not the ones sent)."""
    drift = _wander(False)
    print(f'drift after 60 s at 600 ms, not compensated: {drift * 1e3:.2f} mm')
    assert drift == pytest.approx(11.19e-3, abs=0.05e-3)


def _hold(round_trip, model, depth=0.015, reach=15.0, **tdpa):
    """A slow push (15 s to ``depth`` behind the 20 kN/m wall), then 15 s held; the mean
    displayed and contact forces over the last 3 s."""
    lp = loop(round_trip, operator={'model': model}, tdpa=tdpa)
    r = lp.run(30.0, [(0.2, {'target': (lp.tool.wall_position + depth, 0.0, 0.0),
                             'duration': reach})])
    tail = slice(len(r.t) - 3000, None)
    return r.fxm[tail].mean(), r.fxe[tail].mean(), oscillation(r)


# displayed/contact force ratio in the held push, as reached
HOLD = {(0, 'msd'): 1.000, (0, 'arm'): 0.913, (100, 'arm'): 0.305, (560, 'arm'): 0.603}


@pytest.mark.parametrize('round_trip, model', HOLD)
def test_quasi_static_force_in_a_held_push(round_trip, model):
    """Displayed vs contact force when the push has settled. At ≈ 0 delay within 10 % (msd
    1.000, arm 0.913: the drift correction presses 9 % beyond what the arm holds; 1.000
    without it). With delay the goal is not reached: the operator's hand overshoots the
    wall before the force arrives, the slave spends the energy that came in pressing to
    catch up, and at rest the master may show only what the hand pushes (more would push the
    hand back, output that the slave never returned): 0.305 at 100 ms, 0.603 at 560 ms."""
    fm, fe, osc = _hold(round_trip, model)
    ratio = fm / fe
    print(f'{model}, round trip {round_trip} ms: displayed {fm:.3f} N, contact {fe:.3f} N, '
          f'ratio {ratio:.3f}')
    assert osc < 1e-4
    assert ratio == pytest.approx(HOLD[round_trip, model], abs=0.005)
    if round_trip == 0:
        assert abs(ratio - 1.0) <= 0.1


def test_same_seed_same_run():
    def run(seed):
        r = push(560, duration=3.0, depth=0.02, jitter_ms=20.0, loss=0.2, burst=10.0,
                 seed=seed)
        return np.column_stack([r[name] for name in FIELDS])
    a, b, c = run(11), run(11), run(12)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_stability_map():
    """Round trip × wall stiffness × co-contraction: without the controllers every cell but
    the soft wall held stiffly (c₀ 10 %) at 1 ms diverges; with them every cell is passive
    and settles."""
    args = ([0.0, 560.0], [300.0, 20000.0], [0.01, 0.1])
    off = stability_map(*args, pc_mode='off', duration=3.0)
    on = stability_map(*args, pc_mode='standard', duration=3.0)
    for a, b in zip(off, on):
        print(f'{a.round_trip_ms:5.0f} ms {a.wall_stiffness:6.0f} N/m c0 {a.co_contraction:.2f}: '
              f'off {"stable" if a.stable else "diverges"} ({a.peak_force:.0f} N, W '
              f'{a.min_passivity:.2g} J), on {"stable" if b.stable else "diverges"} '
              f'({b.peak_force:.1f} N)')
        assert b.min_passivity >= -1e-9
    assert [c.stable for c in off] == [False, True, False, False, False, False, False, False]
    assert all(c.stable for c in on)
