"""The telepresence operator: Hill-type muscles, the two-link arm, the msd operator and the
endpoint impedance fit (blocks.telepresence, pure)."""

import math

import pytest

from oossim_ros.blocks.telepresence import muscle as mu
from oossim_ros.blocks.telepresence import operator_arm as arm
from oossim_ros.blocks.telepresence.haptic_device import HapticDevice
from oossim_ros.blocks.telepresence.impedance_fit import fit_endpoint_impedance
from oossim_ros.blocks.telepresence.operator import make_operator
from oossim_ros.config.blocks import HapticDeviceConfig, OperatorConfig
from oossim_ros.config.schema import ParameterError

T = 0.001


def test_hill_curves():
    assert mu.force_length(1.0) == 1.0
    assert mu.force_length(0.5) == mu.force_length(1.5) == 0.0
    assert mu.force_length(0.75) == pytest.approx(0.75)          # 1 − (0.25/0.5)²
    assert mu.force_velocity(0.0) == 1.0 and mu.force_velocity(-1.0) == 0.0
    assert mu.force_velocity(-0.5) == pytest.approx(0.5 / 3.0)    # (1 − 0.5)/(1 + 0.5/0.25)
    assert mu.force_velocity(10.0) == pytest.approx(mu.ECC_PLATEAU, abs=0.02)
    # continuous at ṽ = 0, eccentric slope twice the concentric one
    h = 1e-6
    conc = (mu.force_velocity(0.0) - mu.force_velocity(-h)) / h
    ecc = (mu.force_velocity(h) - mu.force_velocity(0.0)) / h
    assert conc == pytest.approx(1 + 1 / mu.HILL_A, rel=1e-3)
    assert ecc == pytest.approx(2 * conc, rel=1e-3)
    assert mu.passive_elastic(1.0) == 0.0 and mu.passive_elastic(0.8) == 0.0
    assert mu.passive_elastic(1.0 + mu._EPS0) == pytest.approx(1.0)    # F_max at strain ε₀


def test_activation_time_constants():
    """ȧ = (u − a)/τ: 63 % of a step after τ_act rising, after τ_deact falling."""
    ga, gd = mu.activation_factors(T)
    a = 0.0
    for _ in range(10):                 # 10 ms
        a += (1.0 - a) * ga
    assert a == pytest.approx(1 - math.exp(-1), rel=1e-9)
    for _ in range(40):                 # 40 ms
        a += (0.0 - a) * gd
    assert a == pytest.approx((1 - math.exp(-1)) * math.exp(-1), rel=1e-9)


def test_arm26_balanced_moment_arms():
    """Flexors and extensors give equal torque per joint at equal activation (1 %)."""
    for joint in ('r_shoulder', 'r_elbow'):
        flex = sum(getattr(m, joint) * m.f_max for m in mu.ARM26 if getattr(m, joint) > 0)
        ext = -sum(getattr(m, joint) * m.f_max for m in mu.ARM26 if getattr(m, joint) < 0)
        assert flex == pytest.approx(ext, rel=0.01)


def test_kinematics_and_endpoint_mass():
    q = (-0.4, 2.0)
    x, y = arm.forward(*q)
    assert arm.inverse(x, y) == pytest.approx(q, abs=1e-12)
    lxx, lxy, lyy = arm.endpoint_mass(*q)
    assert lxx == pytest.approx(0.782, abs=0.002)      # the push direction: the light one
    assert lyy == pytest.approx(2.694, abs=0.002) and abs(lxy) < 0.02
    with pytest.raises(ParameterError, match='posture'):
        OperatorConfig(posture=(-0.4, 0.0))


@pytest.mark.parametrize('model', ['arm', 'msd'])
def test_reach_and_hold_on_the_device(model):
    """Holding the free handle, the operator carries it to the target and holds it there.
    The arm's lateral (y) mode is lightly damped (endpoint mass 3.2 kg, B 2.7 N·s/m, K 105
    N/m at c₀ 3 %: ζ ≈ 0.07): it rings down with τ ≈ 3 s, from 11 mm to 0.1 mm in 14 s."""
    dev = HapticDevice(HapticDeviceConfig())
    op = make_operator(OperatorConfig(model=model), dev.position)
    op.set_target((0.03, -0.02, 0.01), 0.8)
    for _ in range(14000):
        dev.step(op.step(dev.position, dev.velocity), (0.0, 0.0, 0.0))
    assert dev.position == pytest.approx((0.03, -0.02, 0.01), abs=3e-4)
    assert max(abs(v) for v in dev.velocity) < 2e-3


def test_msd_fit_recovers_its_parameters():
    """The fit is right where the answer is known: M, B, K of the msd operator (the grip in
    series shifts them by < 3 %)."""
    fit = fit_endpoint_impedance(make_operator(OperatorConfig(model='msd')))
    assert fit.mass == pytest.approx(0.55, rel=0.03)
    assert fit.damping == pytest.approx(6.5, rel=0.04)
    assert fit.stiffness == pytest.approx(135.0, rel=0.02)
    assert fit.r2 > 0.999


CO_CONTRACTIONS = (0.01, 0.02, 0.05, 0.1)
# fitted (M kg, B N·s/m, K N/m) at those c₀, as reached
FITS = ((0.829, 3.26, 54.2), (0.842, 4.47, 103.9), (0.880, 8.03, 251.5), (0.938, 13.80, 492.3))


def test_arm_impedance_spans_the_human_ranges():
    """Across c₀ = 1…10 % the fitted endpoint impedance stays in M 0.4–1 kg, B 3–15 N·s/m,
    K 50–500 N/m and spans K (54 → 492) and B (3.3 → 13.8); M is the arm's inertia along
    the push direction (0.78 kg) and stays 0.83–0.94."""
    fits = [fit_endpoint_impedance(make_operator(OperatorConfig(co_contraction=c)))
            for c in CO_CONTRACTIONS]
    for c, f, want in zip(CO_CONTRACTIONS, fits, FITS):
        print(f'c0={c:.2f}: M={f.mass:.3f} kg B={f.damping:.2f} N*s/m K={f.stiffness:.1f} N/m '
              f'r2={f.r2:.4f}')
        assert (f.mass, f.damping, f.stiffness) == pytest.approx(want, rel=0.01)
        assert 0.4 <= f.mass <= 1.0 and 3.0 <= f.damping <= 15.0 and 50 <= f.stiffness <= 500
        assert f.r2 > 0.99
    ks = [f.stiffness for f in fits]
    assert ks == sorted(ks) and ks[0] < 60 and ks[-1] > 450
    assert fits[0].damping < 3.5 and fits[-1].damping > 13


def test_arm_without_reflex_is_much_softer():
    """The stiffness is mostly the delayed, gain-scaled stretch reflex's."""
    with_reflex = fit_endpoint_impedance(make_operator(OperatorConfig(co_contraction=0.05)))
    without = fit_endpoint_impedance(make_operator(OperatorConfig(co_contraction=0.05,
                                                                  reflex_gain=0.0)))
    assert without.stiffness < 0.3 * with_reflex.stiffness
