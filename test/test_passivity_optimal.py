"""Optimal (per-axis) passivity controller: closed form vs scipy, exact dissipation,
standard mode unchanged, delayed stiff contact in 1-D and 6-D."""


import numpy as np
import pytest
from scipy.optimize import minimize

from oossim_ros.blocks import rotation
from oossim_ros.blocks.delay.delay_line import DelayLine, delay_samples
from oossim_ros.blocks.passivity.controller import PassivityController, optimal_beta
from oossim_ros.blocks.satellite.rigid_body import RigidBody

T, EPS = 1e-3, 1e-3


def scipy_beta(F, e, D, bmax, rng):
    """Ground truth by SLSQP in x = β/β_max (constraint scaled to 1, tiny axes fixed at
    0). The problem is convex: the first converged start (uniform, then random) is it."""
    usable = np.abs(F) > EPS
    G, w = bmax * F, T * bmax * F ** 2 / D
    starts = [np.where(usable, 1.0, 0.0)] + [rng.random(6) * usable for _ in range(13)]
    best = np.inf
    for x0 in starts:
        if np.isfinite(best):
            break
        x0 = x0 / float(w @ x0)
        if np.any(x0 > 1):
            continue
        res = minimize(lambda x: float(np.sum((e + x * G) ** 2)), x0,
                       jac=lambda x: 2 * G * (e + x * G), method='SLSQP',
                       bounds=[(0, 1 if u else 0) for u in usable],
                       constraints=[{'type': 'eq', 'fun': lambda x: float(w @ x) - 1,
                                     'jac': lambda x: w}],
                       options={'ftol': 1e-16, 'maxiter': 1000})
        if abs(float(w @ res.x) - 1) < 1e-10 and np.all(res.x >= -1e-14):
            best = min(best, float(res.fun))
    return best


def random_case(rng):
    F = rng.normal(size=6) * rng.choice([1.0, 10.0, 100.0], size=6)
    F[rng.random(6) < 0.2] *= 1e-4                       # some axes below force_epsilon
    e = rng.normal(size=6) * rng.choice([0.001, 0.05, 1.0])
    bmax = float(rng.choice([0.003, 0.03, 0.3, 3.0]))    # small ones make β_max bind
    return F, e, bmax


@pytest.mark.slow
def test_closed_form_matches_scipy():
    rng = np.random.default_rng(0)
    worst_obj, worst_con, better, binding, n = -np.inf, 0.0, 0, 0, 0
    while n < 2000:
        F, e, bmax = random_case(rng)
        usable = np.abs(F) > EPS
        cap = T * bmax * float(np.sum(F[usable] ** 2))
        if cap == 0:
            continue
        D = cap * rng.uniform(1e-4, 0.9999)
        beta, sat = optimal_beta(F.tolist(), e.tolist(), D, T, bmax, EPS)
        beta = np.array(beta)
        assert not sat and np.all(beta >= 0) and np.all(beta <= bmax)
        assert np.all(beta[~usable] == 0)
        con = abs(T * float(np.sum(beta * F ** 2)) - D) / D
        assert con <= 1e-12, con
        ref = scipy_beta(F, e, D, bmax, rng)
        obj = float(np.sum((e + beta * F) ** 2))
        rel = (obj - ref) / ref
        assert rel <= 1e-9, rel
        worst_obj, worst_con = max(worst_obj, rel), max(worst_con, con)
        better += rel < 0
        binding += bool(np.any(beta == bmax))
        n += 1
    print(f'\n{n} cases: worst (obj − scipy)/scipy = {worst_obj:.2e}, closed form better in '
          f'{better}, β_max binding in {binding}, worst constraint error {worst_con:.1e}')
    assert binding > 100


def test_infeasible_saturates_at_beta_max():
    rng = np.random.default_rng(1)
    for _ in range(500):
        F, e, bmax = random_case(rng)
        usable = np.abs(F) > EPS
        cap = T * bmax * float(np.sum(F[usable] ** 2))
        beta, sat = optimal_beta(F.tolist(), e.tolist(), cap * 1.5 + 1e-9, T, bmax, EPS)
        np.testing.assert_array_equal(beta, np.where(usable, bmax, 0.0))
        assert sat == bool(usable.any())


def test_controller_dissipates_exactly_the_deficit():
    rng = np.random.default_rng(2)
    pc = PassivityController.from_params(control_period=T, pc_mode='optimal', beta_max=1e3)
    active = 0
    for _ in range(3000):
        f, v1 = rng.normal(size=6) * 20, rng.normal(size=6)
        v1d = v1 + rng.normal(size=6) * 0.1 - rng.choice([0.0, 0.01]) * f   # often active
        before = pc.observed + pc.dissipated + T * float(f @ (v1d - v1))
        out = pc.step(f, v1, v1d)
        assert not out.saturated
        scale = abs(out.observed) + out.dissipated
        if before < 0:
            active += 1
            assert out.passivity == pytest.approx(0.0, abs=1e-12 * scale)
            np.testing.assert_array_equal(out.command, v1d + out.beta * f)
        else:
            assert np.all(out.beta == 0) and out.passivity == pytest.approx(before, rel=1e-12)
            np.testing.assert_array_equal(out.command, v1d)
    assert active > 500


def test_optimal_saturation_is_counted():
    pc = PassivityController.from_params(control_period=T, pc_mode='optimal', beta_max=1e-6)
    out = pc.step(np.array([1.0, 2.0, 0, 0, 0, 0]), np.ones(6), np.zeros(6))
    assert out.saturated and pc.saturations == 1 and out.passivity < 0
    np.testing.assert_array_equal(out.beta, [1e-6, 1e-6, 0, 0, 0, 0])


def test_standard_mode_unchanged():
    """Bit-exact against the documented scalar rule."""
    rng = np.random.default_rng(3)
    pc = PassivityController.from_params(control_period=T, pc_mode='standard', beta_max=0.05)
    W = Ed = 0.0
    sats = 0
    for _ in range(3000):
        f, v1, v1d = rng.normal(size=6) * 10, rng.normal(size=6), rng.normal(size=6)
        if rng.random() < 0.1:
            f *= 1e-5
        out = pc.step(f, v1, v1d)
        W += T * float(f @ (v1d - v1))
        n2 = float(f @ f)
        beta = 0.0
        if W + Ed < 0 and n2 > EPS ** 2:
            beta = min(-(W + Ed) / (T * n2), 0.05)
            sats += beta == 0.05
            Ed += T * beta * n2
        np.testing.assert_array_equal(out.beta, np.full(6, beta))
        np.testing.assert_array_equal(out.command, v1d + beta * f)
        assert (out.observed, out.dissipated, pc.saturations) == (W, Ed, sats)
    assert sats > 0


def delayed_contact(mode: str, six_d: bool, beta_max: float, force_epsilon: float,
                    delay_ms=20.0, k_wall=2e4, duration=3.0):
    """Satellite (100 kg, 0.05 m/s along x) rendered by an ideal plant through a delay,
    bouncing on a spring wall. 6-D: inclined wall, contact point off the COM (force and
    torque on several axes). Returns (energy-equivalent speeds after each contact,
    min W + E_d, RMS ‖v2 − v1‖)."""
    m, v0 = 100.0, 0.05
    sat = RigidBody(m, np.diag([6.0, 6.0, 6.0]), [0, 0, 0], [1, 0, 0, 0],
                    [v0, 0, 0, 0, 0, 0])
    line = DelayLine(delay_samples(delay_ms * 1e-3, T))
    pc = PassivityController.from_params(control_period=T, pc_mode=mode, beta_max=beta_max,
                                         force_epsilon=force_epsilon)
    n = np.array([1.0, 0.6, -0.4]) / np.linalg.norm([1.0, 0.6, -0.4]) if six_d \
        else np.array([1.0, 0, 0])
    r_c = np.array([0.0, 0.15, 0.1]) if six_d else np.zeros(3)
    p, q, wall = np.zeros(3), np.array([1.0, 0, 0, 0]), float(n @ r_c) + 0.01
    in_contact, speeds, min_pass, sq = False, [], np.inf, 0.0
    steps = int(duration / T)
    for _ in range(steps):
        arm = rotation.to_matrix(q) @ r_c
        depth = float(n @ (p + arm)) - wall
        f = np.zeros(6)
        if depth > 0:
            f[:3] = -k_wall * depth * n
            f[3:] = np.cross(arm, f[:3])
        touching = depth > 0
        if in_contact and not touching:
            speeds.append(np.sqrt(2 * sat.kinetic_energy() / m))
        in_contact = touching
        sat.step_euler(f, T)
        v1 = sat.twist_world()
        out = pc.step(f, v1, line.push(v1))
        min_pass = min(min_pass, out.passivity)
        sq += float(np.sum((out.command - v1) ** 2))
        p = p + T * out.command[:3]
        q = rotation.integrate_world(q, out.command[3:], T)
    return speeds, min_pass, np.sqrt(sq / steps)


@pytest.mark.parametrize('six_d', [False, True], ids=['1d', '6d'])
def test_delayed_contact(six_d):
    v0 = 0.05
    # force_epsilon=0: with the default 1e-3 N, a last contact sample with all |F_i| below
    # it leaves its (≈1e-9 J) deficit pending by design, which the 6-D optimal run hits
    runs = {mode: delayed_contact(mode, six_d, 10.0, 0.0)
            for mode in ('off', 'standard', 'optimal')}
    for mode, (speeds, min_pass, rms) in runs.items():
        print(f'\n{"6d" if six_d else "1d"} {mode:8s}: speeds after contact '
              f'{np.round(speeds, 6).tolist()}, min W+E_d {min_pass:.3e}, '
              f'RMS |v2-v1| {rms:.6e}')
    speeds, min_pass, _ = runs['off']
    assert speeds and speeds[0] > v0 * 1.05 and min_pass < 0
    for mode in ('standard', 'optimal'):
        speeds, min_pass, _ = runs[mode]
        # what remains (~1e-5 relative) is explicit Euler's own gain, not the delay's
        assert speeds and all(s <= v0 * (1 + 1e-4) for s in speeds), (mode, speeds)
        assert min_pass >= -1e-12, mode
    rms_std, rms_opt = runs['standard'][2], runs['optimal'][2]
    if six_d:
        assert rms_opt < rms_std
    else:   # one loaded axis: the constraint fixes β, optimal == standard
        assert rms_opt == pytest.approx(rms_std, rel=1e-9)


def test_mode_switch_is_bumpless_and_starts_passive():
    """A contact with a delayed twist: switching the controller off mid-contact and on again
    changes the command per cycle no more than the contact itself does (the difference the
    switch makes fades out), and the switch on writes off the deficit left while off."""
    from oossim_ros.blocks.passivity.controller import PassivityController
    T, n = 1e-3, 800
    pc = PassivityController.from_params(control_period=T, pc_mode='standard', beta_max=1.0)
    t = np.arange(n) * T
    force = np.zeros((n, 6))
    force[:, 0] = -200 * np.sin(np.pi * t / (n * T))             # one push, 0.8 s
    v1 = np.zeros((n, 6))
    v1[:, 0] = 0.05 * np.cos(np.pi * t / (n * T))
    v1d = np.vstack([np.repeat(v1[:1], 20, 0), v1[:-20]])       # 20 ms delay
    u = []
    for k in range(n):
        if k == 200:
            assert pc.set_mode('off', 100) == 0.0
        if k == 500:
            assert pc.set_mode('standard', 100) > 0.0        # the deficit while off
            assert pc.observed + pc.dissipated + pc.written_off == pytest.approx(0.0, abs=1e-12)
        out = pc.step(force[k], v1[k], v1d[k])
        u.append(out.command - v1d[k])
    u = np.array(u)[:, 0]
    du = np.abs(np.diff(u))
    normal = du[np.r_[5:195, 505:795]].max()                   # never more than this
    assert du[195:305].max() <= 1.5 * normal
    assert du[495:605].max() <= 1.5 * normal
    assert np.abs(u[305:495]).max() < 1e-15                   # off: no correction left
    assert abs(u[199]) > 1e-3                                  # (it was correcting)
    assert pc.observed + pc.dissipated + pc.written_off >= -1e-12
