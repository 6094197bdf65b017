"""Both ends of the bilateral TDPA, alone, against adversarial inputs (blocks.telepresence,
pure): the observers never go negative, the master's exact observer books the device's
real displacement work, lost packets are harmless, the drift correction is free in free
space and the optimal β dissipates the same energy closer to the drift-corrected ideal."""

import math

import numpy as np
import pytest

from oossim_ros.blocks.telepresence import packet as pk
from oossim_ros.blocks.telepresence.bilateral_tdpa import MasterTdpa, SlaveTdpa
from oossim_ros.blocks.telepresence.haptic_device import HapticDevice
from oossim_ros.config.blocks import BilateralTdpaConfig, HapticDeviceConfig

T = 0.001


def _remote(rng, k, e_in, lost):
    """A remote packet with random force/velocity/position; cumulative E_in grows."""
    return pk.make(k + 1, k * T, rng.normal(0, 0.2, 3), rng.normal(0, 5, 3),
                   rng.normal(0, 0.02, 3), e_in, 0.0) if not lost else None


@pytest.mark.parametrize('observer', ['exact', 'sampled'])
def test_master_never_lets_out_more_than_came_in(observer):
    """Random slave forces (up to ~15 N), a random hand on the device, a random remote E_in
    that only grows and 30 % of packets lost: W_M = E_in,S − E_out,M ≥ 0 at every step; the
    exact observer's ledger is the device's displacement work Σ F_m·Δx."""
    rng = np.random.default_rng(1)
    master = MasterTdpa(BilateralTdpaConfig(master_observer=observer))
    dev = HapticDevice(HapticDeviceConfig())
    held, e_remote, work, active = pk.EMPTY, 0.0, 0.0, 0
    for k in range(20000):
        e_remote += rng.exponential(2e-5) if rng.random() < 0.3 else 0.0
        rx = _remote(rng, k, e_remote, rng.random() < 0.3)
        held = rx or held
        hand = tuple(rng.normal(0, 3, 3) - 40.0 * np.array(dev.position))
        x0 = dev.position
        f, tx = master.step(dev.velocity, x0, held, dev.free_velocity(hand), dev.compliance)
        dev.step(hand, f)
        work += sum(f[i] * (dev.position[i] - x0[i]) for i in range(3))
        assert master.observed >= -1e-12
        active += master.alpha > 0
        if observer == 'exact':
            assert tx.velocity == pytest.approx(dev.velocity, abs=1e-15)
            assert tx.position == pytest.approx(dev.position, abs=1e-15)
    assert active > 2000                      # the controller had work to do
    if observer == 'exact':
        assert master.e_out - master.e_in == pytest.approx(work, abs=1e-12)
    else:                                     # what the sampled ledger misses
        assert abs(master.e_out - master.e_in - work) > 1e-4


@pytest.mark.parametrize('mode', ['standard', 'optimal'])
def test_slave_never_lets_out_more_than_came_in(mode):
    """Random interaction forces, received velocities and positions, 30 % lost: W_S ≥ 0 at
    every step, whatever the drift correction asks for."""
    rng = np.random.default_rng(2)
    slave = SlaveTdpa(BilateralTdpaConfig(pc_mode=mode, beta_max=0.01))
    held, e_remote, active = pk.EMPTY, 0.0, 0
    for k in range(20000):
        e_remote += rng.exponential(2e-5) if rng.random() < 0.3 else 0.0
        held = _remote(rng, k, e_remote, rng.random() < 0.3) or held
        force = tuple(rng.normal(0, 5, 3)) if rng.random() < 0.8 else (0.0, 0.0, 0.0)
        v, tx = slave.step(force, held)
        assert slave.observed >= -1e-12
        active += max(slave.beta) > 0
        assert tx.force == force and tx.e_in == slave.e_in
    assert active > 2000
    if mode == 'optimal':
        assert slave.saturations > 0          # the bound bit; the scalar rest kept W ≥ 0


def test_lost_packets_only_delay_the_budget():
    """The same stream with every other packet lost: the slave's ledger ends where it ends
    without loss once the newest packet is in (cumulative energies)."""
    rng = np.random.default_rng(3)
    stream = []
    e = 0.0
    for k in range(4000):
        e += 1e-4
        stream.append(pk.make(k + 1, k * T, (0.01, 0, 0), (0, 0, 0), (0, 0, 0), e, 0.0))
    forces = [(-abs(rng.normal(2, 1)), 0.0, 0.0) for _ in stream]
    full, lossy = SlaveTdpa(BilateralTdpaConfig()), SlaveTdpa(BilateralTdpaConfig())
    held = pk.EMPTY
    for k, p in enumerate(stream):
        full.step(forces[k], p)
        held = p if k % 2 == 0 or k == len(stream) - 1 else held
        lossy.step(forces[k], held)
        assert lossy.observed >= -1e-12
    assert lossy.remote_e_in == full.remote_e_in
    assert lossy.e_out == pytest.approx(full.e_out, rel=1e-3)


def test_drift_correction_is_free_in_free_space():
    """No force: the slave's set-point is brought to the master's (received) position,
    though the velocities it received were wrong, and its ledger stays at zero."""
    slave = SlaveTdpa(BilateralTdpaConfig(), setpoint=(1.0, 2.0, 3.0))
    for k in range(4000):
        p = (0.01 * min(k, 1000) * T, -0.005, 0.0)      # the master moved 10 mm in x
        rx = pk.make(k + 1, k * T, (0.0, 0.0, 0.0), (0, 0, 0), p, 0.0, 0.0)
        slave.step((0.0, 0.0, 0.0), rx)
        if k == 0:
            assert slave.offset == pytest.approx((1.0, 2.005, 3.0))
    assert slave.setpoint == pytest.approx((1.01, 2.0, 3.0), abs=2e-5)   # e^(−k·3 s)·10 mm
    assert slave.e_in == slave.e_out == 0.0


def test_drift_correction_in_contact_waits_for_energy():
    """Against a force along the drift it costs energy: without budget none is applied."""
    slave = SlaveTdpa(BilateralTdpaConfig(drift_contact_force=0.0))
    for k in range(2000):
        rx = pk.make(k + 1, k * T, (0.0, 0.0, 0.0), (0, 0, 0), (0.01 if k else 0.0, 0, 0),
                     0.0, 0.0)
        slave.step((-2.0, 0.0, 0.0), rx)
    assert slave.setpoint == (0.0, 0.0, 0.0) and slave.e_out == 0.0


def test_optimal_beta_is_closer_to_the_drift_corrected_velocity():
    """Same deficit, same dissipation: the per-axis β leaves the command nearer v_raw + v_dc
    than the scalar β."""
    def one(mode):
        slave = SlaveTdpa(BilateralTdpaConfig(pc_mode=mode, beta_max=100.0))
        slave.step((0.0, 0.0, 0.0), pk.make(1, 0.0, (0, 0, 0), (0, 0, 0), (0, 0, 0), 0.0, 0.0))
        rx = pk.make(2, T, (0.05, 0.02, -0.01), (0, 0, 0), (0.004, -0.003, 0.002), 1e-6, 0.0)
        force = (-3.0, -1.0, 0.5)
        v, _ = slave.step(force, rx)
        ideal = np.array(rx.velocity) + np.array(slave.drift) * slave.config.drift_gain \
            * 0.2 / (0.2 + math.sqrt(sum(f * f for f in force)))
        return np.array(v), ideal, slave
    vs, ideal, s_std = one('standard')
    vo, _, s_opt = one('optimal')
    assert s_std.e_out == pytest.approx(s_opt.e_out, rel=1e-9)
    assert s_std.observed == pytest.approx(0.0, abs=1e-15)
    assert s_opt.observed == pytest.approx(0.0, abs=1e-15)
    assert np.linalg.norm(vo - ideal) < np.linalg.norm(vs - ideal)


def test_without_the_controllers_the_observers_go_negative():
    """pc_mode 'off' only observes: a slave pushing into a force with no energy in."""
    slave = SlaveTdpa(BilateralTdpaConfig(pc_mode='off'))
    for k in range(100):
        rx = pk.make(k + 1, k * T, (0.05, 0, 0), (0, 0, 0), (0, 0, 0), 0.0, 0.0)
        v, _ = slave.step((-5.0, 0.0, 0.0), rx)
        assert v == (0.05, 0.0, 0.0)
    assert slave.observed == pytest.approx(-100 * T * 5.0 * 0.05)
    with pytest.raises(ValueError, match='pc_mode'):
        slave.set_mode('on')
