"""Integrators of the rigid body: euler vs passive vs reference (run with -s for figures)."""

import numpy as np
import pytest

from oossim_ros.blocks.satellite.ideal_loop import contact_run, tumbler_run
from oossim_ros.blocks.satellite.rigid_body import RigidBody

INTEGRATORS = ('euler', 'passive', 'reference')
INERTIA = np.array([[6.0, 0.5, 0.0], [0.5, 8.0, 0.2], [0.0, 0.2, 10.0]])
F0, TAU0 = np.array([20.0, 10.0, -4.0]), np.array([0.3, -0.2, 0.4])
TOL_OBS = -1e-12


def pulse_run(integrator: str, T: float, width: float = 2.0, coast: float = 1.0):
    """Half-sine force + torque pulse (world axes) of `width` s from rest, then coasting.
    Returns (body, linear impulse, angular impulse, min observed energy)."""
    b = RigidBody(100.0, INERTIA, [0, 0, 0], [1, 0, 0, 0], [0] * 6, integrator=integrator)
    imp_p, imp_l, min_obs = np.zeros(3), np.zeros(3), np.inf
    for k in range(int(round((width + coast) / T))):
        s = np.sin(np.pi * k * T / width) if k * T < width else 0.0
        w = np.concatenate((F0 * s, TAU0 * s))
        imp_p += T * w[:3]
        imp_l += T * w[3:]
        b.step(w, T)
        min_obs = min(min_obs, b.observed_energy)
    return b, imp_p, imp_l, min_obs


def test_step_euler_mode_is_step_euler():
    a = RigidBody(100.0, INERTIA, [0, 0, 1], [1, 0, 0, 0], [0.05, 0, 0, 0.1, 0.2, 0.3])
    b = RigidBody(100.0, INERTIA, [0, 0, 1], [1, 0, 0, 0], [0.05, 0, 0, 0.1, 0.2, 0.3])
    w = np.array([3.0, -1.0, 2.0, 0.1, 0.0, -0.2])
    for _ in range(100):
        a.step(w, 0.01)
        b.step_euler(w, 0.01)
    for x, y in zip(vars(a.state).values(), vars(b.state).values()):
        np.testing.assert_array_equal(x, y)


@pytest.mark.slow
def test_known_pulse_momentum_and_drift():
    """Every integrator delivers the applied impulse within 0.5 %; euler's position drift
    against the reference grows with T; passive never shows negative observed energy."""
    print('\nhalf-sine pulse, 2 s wide, from rest, 1 s coast (errors relative to impulse):')
    drift = {}
    for T in (1e-3, 1e-2):
        runs = {integ: pulse_run(integ, T) for integ in INTEGRATORS}
        ref = runs['reference'][0]
        for integ, (b, imp_p, imp_l, min_obs) in runs.items():
            err_p = np.linalg.norm(b.state.momentum - imp_p) / np.linalg.norm(imp_p)
            err_l = np.linalg.norm(b.angular_momentum_world() - imp_l) / np.linalg.norm(imp_l)
            drift[integ, T] = np.linalg.norm(b.state.position - ref.state.position)
            print(f'  T={T * 1e3:4.0f} ms {integ:9s} |Δp|/P={err_p:.2e} |ΔL|/J={err_l:.2e} '
                  f'drift vs reference={drift[integ, T]:.3e} m  min E_obs={min_obs:.2e} J')
            assert err_p < 5e-3 and err_l < 5e-3
            if integ == 'passive':
                assert min_obs >= TOL_OBS and b.guarded == 0
            if integ == 'euler':
                assert min_obs < 0     # the observer shows Euler's active energy
    assert drift['euler', 1e-2] > 5 * drift['euler', 1e-3] > 0


def test_passive_pushed_from_rest_is_not_stalled():
    """Constant force from rest: the observer sees the port energy, nothing is removed."""
    b = RigidBody(100.0, INERTIA, [0, 0, 0], [1, 0, 0, 0], [0] * 6, integrator='passive')
    w = np.array([20.0, -5.0, 3.0, 0, 0, 0])
    for _ in range(500):
        b.step(w, 0.01)
    np.testing.assert_allclose(b.state.momentum, w[:3] * 5.0, rtol=1e-9)
    assert b.dissipated_energy < 1e-9 * b.kinetic_energy()


@pytest.mark.parametrize('k_wall', [2e4, 1e5])
def test_stiff_contact_euler_gains_passive_never(k_wall):
    """Euler gains energy at some bounces (phase-dependent, worst case growing with T);
    passive never gains at any contact and its observer never goes negative."""
    worst = []
    print(f'\nspring walls k={k_wall:.0e} N/m, 100 kg at 0.05 m/s: KE after/before − 1 per contact')
    for T in (1e-3, 4e-3, 1e-2):
        r_e, _, _ = contact_run('euler', T, k_wall)
        r_p, min_obs, b = contact_run('passive', T, k_wall)
        print(f'  T={T * 1e3:4.0f} ms euler   ' + ' '.join(f'{x - 1:+.2e}' for x in r_e))
        print(f'  T={T * 1e3:4.0f} ms passive ' + ' '.join(f'{x - 1:+.2e}' for x in r_p)
              + f'   min E_obs={min_obs:.1e} J dissipated={b.dissipated_energy:.4f} J')
        assert len(r_e) >= 5 and len(r_p) >= 3
        assert r_e.max() > 1.0 + 1e-6
        assert np.all(r_p <= 1.0 + 1e-9)
        assert min_obs >= TOL_OBS and b.guarded == 0
        worst.append(r_e.max() - 1.0)
    assert worst[0] < worst[1] < worst[2]


def test_passive_damper_acts_along_the_contact_force():
    """Oblique bounce on a frictionless wall: the tangential velocity is untouched."""
    r, _, b = contact_run('passive', 1e-2, 1e5, duration=4.0, twist=(0.05, 0.03, -0.02, 0, 0, 0))
    assert len(r) == 1 and b.velocity[0] < 0
    np.testing.assert_allclose(b.velocity[1:], [0.03, -0.02], rtol=1e-12)


@pytest.mark.slow
def test_torque_free_tumbler():
    print('\ntorque-free I=diag(1,2,3), ω0=(0.01,1,0.01) rad/s, 60 s at T=10 ms:')
    res = {i: tumbler_run(i) for i in INTEGRATORS}
    for i, (h, l_err, obs, l0) in res.items():
        print(f'  {i:9s} H/H0−1 end={h[-1]:+.2e} max={h.max():+.2e}  |L−L0| end={l_err[-1]:.2e} '
              f'max={l_err.max():.2e} N·m·s (|L0|={l0:.3f})  min E_obs={obs.min():.1e} J')
    h_e, l_e, obs_e, _ = res['euler']
    h_p, l_p, obs_p, _ = res['passive']
    assert h_e[-1] > 1e-3 and obs_e.min() < 0
    assert np.all(np.abs(h_p) <= 1e-3) and h_p.max() <= 1e-12
    assert obs_p.min() >= TOL_OBS
    assert l_p.max() < l_e.max()
    assert res['reference'][1].max() < 1e-9 and np.abs(res['reference'][0]).max() < 1e-9


def test_guard_zero_wrench_with_negative_observer():
    """A deficit that cannot be removed stays pending; zero wrenches never give NaN."""
    b = RigidBody(100.0, np.eye(3), [0, 0, 0], [1, 0, 0, 0], [0.05, 0, 0, 0, 0, 0],
                  integrator='passive')
    b.step(np.array([-5000.0, 0, 0, 0, 0, 0]), 0.01)   # port −2.5 J > stored 0.125 J
    assert b.guarded == 1 and b.observed_energy < 0
    pending = None
    for _ in range(5):
        b.step(np.zeros(6), 0.01)
        assert np.all(np.isfinite(b.twist_world())) and np.all(np.isfinite(b.beta))
        assert np.isfinite(b.observed_energy) and b.observed_energy < 0
        if pending is not None:
            assert b.observed_energy == pytest.approx(pending, rel=1e-12)
        pending = b.observed_energy
    assert b.guarded == 6
    np.testing.assert_array_equal(b.velocity, 0.0)


def test_invalid_integrator_rejected():
    with pytest.raises(ValueError, match='integrator'):
        RigidBody(1.0, np.eye(3), [0, 0, 0], [1, 0, 0, 0], [0] * 6, integrator='rk45')
