"""KR-120-class arm plant: description, DC motors, both physics back-ends (no ROS)."""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.arm.description import ArmDescription
from oossim_ros.blocks.robot.arm.plant import ArmPlant
from oossim_ros.blocks.robot.arm.description import FLANGE_DOWN
from oossim_ros.blocks.robot.arm.dc_motor import DCMotorBank, MotorParams, kr120_motor_params
from oossim_ros.blocks.robot.latency import LatencyFifo
from oossim_ros.blocks.robot.plant import Payload
from oossim_ros.config.blocks import ArmConfig
from oossim_ros.config.schema import ParameterError
from oossim_ros.tools import compare_backends as cb

G = np.array([0.0, 0.0, -9.81])
BACKENDS = ['mujoco', 'pinocchio']
TILT = (math.cos(0.2), math.sin(0.2) * 0.6, 0.0, math.sin(0.2) * 0.8)
FULL_INERTIA = [[5.0, 0.2, 0.1], [0.2, 6.0, -0.3], [0.1, -0.3, 7.0]]


# --- description: URDF and MJCF are one model ------------------------------------------------
def test_urdf_and_mjcf_agree_on_kinematics_and_inertia():
    pay = Payload(80.0, np.array([0.1, -0.05, -0.25]), np.array(FULL_INERTIA))
    desc = ArmDescription().with_payload(pay, (0.5, 0.6, 0.7))
    arm = kr120_motor_params(desc.velocity_limit).armature
    pm = pin.buildModelFromXML(desc.urdf())
    pm.armature[:] = arm
    pd = pm.createData()
    mm = mujoco.MjModel.from_xml_string(desc.mjcf(armature=arm))
    md = mujoco.MjData(mm)
    assert pm.nq == mm.nq == 6
    assert [pm.names[i] for i in range(1, 7)] == desc.joint_names
    rng = np.random.default_rng(1)
    worst = dict(pos=0.0, rot=0.0, mass_matrix=0.0, bias=0.0)
    for _ in range(20):
        q = rng.uniform(desc.lower, desc.upper)
        v = rng.normal(size=6)
        pin.forwardKinematics(pm, pd, q, v)
        pin.updateFramePlacements(pm, pd)
        md.qpos[:], md.qvel[:] = q, v
        mujoco.mj_forward(mm, md)
        ref = desc.forward_kinematics(q)
        frames = [(name, md.xpos[mm.body(name).id], md.xmat[mm.body(name).id])
                  for name in [j.link for j in desc.joints]]
        frames += [(s, md.site_xpos[mm.site(s).id], md.site_xmat[mm.site(s).id])
                   for s in ('flange', 'ft_sensor')]
        for name, p_mj, r_mj in frames:
            o = pd.oMf[pm.getFrameId(name)]
            for p_other, r_other in ((p_mj, r_mj.reshape(3, 3)), ref[name]):
                worst['pos'] = max(worst['pos'], np.abs(o.translation - p_other).max())
                worst['rot'] = max(worst['rot'], np.abs(o.rotation - r_other).max())
        o_s = pd.oMf[pm.getFrameId('ft_sensor')]
        np.testing.assert_allclose(md.xipos[mm.body('mockup').id], o_s.act(pay.com), atol=1e-9)
        m_pin = pin.crba(pm, pd, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        m_mj = np.zeros((6, 6))
        mujoco.mj_fullM(mm, md, m_mj)
        worst['mass_matrix'] = max(worst['mass_matrix'],
                                   np.abs(m_pin - m_mj).max() / np.abs(m_mj).max())
        bias = pin.nonLinearEffects(pm, pd, q, v)
        worst['bias'] = max(worst['bias'], np.abs(bias - md.qfrc_bias).max() /
                            np.abs(md.qfrc_bias).max())
    print(f'\nURDF vs MJCF worst: {worst}')
    assert worst['pos'] < 1e-9 and worst['rot'] < 1e-9
    assert worst['mass_matrix'] < 1e-9 and worst['bias'] < 1e-9
    # body by body: masses, COM and inertia (Pinocchio merges the fixed links into link 6)
    for k, j in enumerate(desc.joints[:5]):
        b = mm.body(j.link).id
        assert mm.body_mass[b] == pytest.approx(j.inertial.mass, rel=1e-12)
        assert pm.inertias[k + 1].mass == pytest.approx(j.inertial.mass, rel=1e-12)
        np.testing.assert_allclose(pm.inertias[k + 1].lever, j.inertial.com, atol=1e-12)
        np.testing.assert_allclose(pm.inertias[k + 1].inertia, j.inertial.matrix(), atol=1e-9)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, mm.body_iquat[b])
        rot = rot.reshape(3, 3)
        np.testing.assert_allclose(rot @ np.diag(mm.body_inertia[b]) @ rot.T,
                                   j.inertial.matrix(), atol=1e-9)
    m6 = sum(mm.body_mass[mm.body(n).id] for n in ('link_6', 'ft_adapter', 'mockup'))
    assert pm.inertias[6].mass == pytest.approx(m6, rel=1e-12)
    assert mm.body_mass[mm.body('mockup').id] == pytest.approx(80.0)
    np.testing.assert_allclose(mm.dof_armature, arm, rtol=1e-12)
    np.testing.assert_allclose(pm.armature, arm, rtol=1e-12)


def test_kinematic_parameters_are_kr120_class():
    d = ArmDescription()
    q_stretched = np.array([0.0, 0.0, -math.atan2(0.041, 1.0), 0.0, 0.0, 0.0])
    fk = d.forward_kinematics(q_stretched)
    wrist = fk['link_4'][0]
    assert wrist[0] == pytest.approx(2.5, abs=0.01)     # "R2500": reach to the wrist centre
    assert wrist[2] == pytest.approx(0.675, abs=1e-9)
    assert np.degrees(d.velocity_limit).tolist() == pytest.approx([136, 130, 120, 292, 258, 284])


# --- DC motor ------------------------------------------------------------------------------
def one_motor(**kw) -> MotorParams:
    base = dict(gear_ratio=200.0, torque_constant=1.0, emf_constant=1.0, resistance=0.5,
                inductance=1e-3, rotor_inertia=3e-3, voltage_max=560.0, current_max=40.0,
                efficiency=0.9, viscous=0.0, coulomb=0.0, coulomb_velocity=5e-3)
    base.update(kw)
    return MotorParams(**{k: [v] for k, v in base.items()})


def test_dc_motor_stall_and_no_load_steady_states():
    p = one_motor()
    tau_e = p.electrical_time_constant[0]
    # stall (locked rotor): i -> V/R, exact first-order rise
    bank = DCMotorBank(p, 0.0, 0.0)
    v = np.array([10.0])                                   # 20 A < I_max
    bank.advance(v, np.zeros(1), tau_e)
    assert bank.current[0] == pytest.approx(20.0 * (1 - math.exp(-1)), rel=1e-12)
    for _ in range(100):
        tau = bank.advance(v, np.zeros(1), 1e-3)
    assert bank.current[0] == pytest.approx(v[0] / p.resistance[0], rel=1e-12)
    assert tau[0] == pytest.approx(0.9 * 200 * 1.0 * 20.0, rel=1e-12)     # η N Kt V/R
    # no-load: a free inertia driven at constant V runs up to V/(Ke·N)
    bank = DCMotorBank(p, 0.0, 0.0)
    inertia, h, qd = 50.0 + p.armature[0], 2e-4, np.zeros(1)
    for _ in range(3000):
        tau = bank.advance(np.array([300.0]), qd, h)
        qd = qd + h * tau / inertia
    assert qd[0] == pytest.approx(300.0 / (1.0 * 200), rel=1e-6)
    assert abs(bank.current[0]) < 1e-6
    assert p.no_load_speed[0] == pytest.approx(560.0 / 200)


def test_dc_motor_saturation_and_exact_integration():
    p = one_motor(viscous=3.0, coulomb=5.0)
    bank = DCMotorBank(p, 1e6, 0.0)
    volt = bank.command_voltage(np.ones(1), np.zeros(1), np.zeros(1), np.zeros(1))
    assert volt[0] == 560.0 and bank.voltage_limited[0]
    assert bank.saturation_counts['voltage'] == 1
    # stall at V_max: V/R = 1120 A would flow; the drive holds I_max
    cur, taus = [], []
    for _ in range(50):
        taus.append(bank.advance(volt, np.zeros(1), 2e-4)[0])
        cur.append(bank.current[0])
    assert max(cur) == pytest.approx(40.0) and max(cur) <= 40.0
    assert max(taus) <= p.peak_torque[0] + 1e-9
    # exact update vs a fine reference (explicit Euler, 1e5 substeps, current clamp)
    for i0, volt, qd in ((0.0, 30.0, 0.5), (10.0, -80.0, -1.0), (-5.0, 560.0, 0.1)):
        bank.current = np.array([i0])
        tau = bank.advance(np.array([volt]), np.array([qd]), 1e-3)
        n, i, acc = 20000, i0, 0.0
        dt = 1e-3 / n
        for _ in range(n):
            acc += i * dt
            i = min(40.0, max(-40.0, i + dt * (volt - 0.5 * i - 200.0 * qd) / 1e-3))
        assert bank.current[0] == pytest.approx(i, rel=1e-3, abs=1e-3)
        ref_tau = 0.9 * 200 * acc / 1e-3 - (3.0 * qd + 5.0 * math.tanh(qd / 5e-3))
        assert tau[0] == pytest.approx(ref_tau, rel=1e-3, abs=1e-2)


def test_latency_fifo():
    f = LatencyFifo(3, 0)
    assert [f.push(k) for k in range(1, 7)] == [0, 0, 0, 1, 2, 3]
    assert LatencyFifo(0).push('x') == 'x'
    with pytest.raises(ValueError):
        LatencyFifo(-1)


# --- plant: rest, free motion, tracking, contact, limits --------------------------------
@pytest.mark.parametrize('backend', BACKENDS)
@pytest.mark.parametrize('kw', [
    {},
    dict(mockup_com=(0.1, -0.05, -0.25), initial_orientation=TILT, mockup_mass=80.0,
         mockup_inertia=np.ravel(FULL_INERTIA).tolist(), contact_enabled=False),
], ids=['default', 'offset-tilted'])
def test_hanging_at_rest_wrench_is_weight(backend, kw):
    p = ArmPlant.from_params(backend=backend, **kw)
    pos0, quat0 = p.tcp_pose()
    for _ in range(300):
        p.step(np.zeros(6))
    pos, quat = p.tcp_pose()
    r = rotation.to_matrix(quat)
    w = p.flange_wrench()
    mg = p.payload.mass * G
    r_com = p.mockup_com_world() - pos
    np.testing.assert_allclose(r_com, r @ p.payload.com, atol=1e-9)
    np.testing.assert_allclose(r @ w[:3], mg, atol=1e-6 * np.linalg.norm(mg))
    np.testing.assert_allclose(r @ w[3:], np.cross(r_com, mg), atol=1e-6 * np.linalg.norm(mg))
    np.testing.assert_array_equal(p.contact_wrench_world(), np.zeros(6))
    assert np.linalg.norm(pos - pos0) < 1e-6
    if 'initial_orientation' in kw:
        np.testing.assert_allclose(np.abs(quat @ np.asarray(TILT)), 1.0, atol=1e-9)
    print(f'\n{backend}: rest wrench (sensor frame) {np.round(w, 3)}; drift '
          f'{np.linalg.norm(pos - pos0):.1e} m; q = {np.round(np.degrees(p.joint_positions()), 2)}')


@pytest.fixture(scope='module')
def scenario_runs():
    """The compare_backends scenarios on both back-ends, run once for several tests."""
    return {b: dict(free=cb.free_motion(b, duration=1.4),
                    wall=cb.contact(b, speed=0.05, approach=0.7, hold=0.0))
            for b in BACKENDS}


@pytest.mark.parametrize('backend', BACKENDS)
def test_free_motion_compensation_residual(backend, scenario_runs):
    """Smooth 0.2 m move with ~1 m/s² and a rotation, plus a 20 N push on the COM while
    accelerating: the payload-compensated flange wrench gives back the push (zero without
    it)."""
    r = scenario_runs[backend]['free']
    res = np.abs(r['residual'])
    acc = np.linalg.norm(r['acc'][:, :3], axis=1)
    print(f'\n{backend}: peak |a| {acc.max():.2f} m/s²; compensation residual '
          f'{res[:, :3].max():.2e} N, {res[:, 3:].max():.2e} N·m')
    assert acc.max() > 0.8                       # the test did accelerate the mock-up
    assert acc[400:700].max() > 0.5              # … also during the push
    assert res[:, :3].max() < 0.05 and res[:, 3:].max() < 0.05
    np.testing.assert_allclose(r['pos'][-1], np.array([1.35, 0.0, 1.5]) + cb.FREE_MOVE[:3],
                               atol=1e-3)
    assert all(v == 0 for v in r['events'].values())


def test_twist_tracking_delay_and_bandwidth():
    figures = {}
    for backend in BACKENDS:
        r = cb.twist_response(backend)
        figures[backend] = r
        print(f'\n{backend}: step delay {r["step_delay_ms"]:.2f} ms, overshoot '
              f'{r["overshoot"] * 100:.1f} %, bandwidth {r["bandwidth_hz"]:.1f} Hz; gain '
              f'{np.round(r["gain"], 2)}; phase delay ms {np.round(r["phase_delay_ms"], 1)}')
        assert 5.0 < r['step_delay_ms'] < 30.0
        assert 10.0 < r['bandwidth_hz'] < 60.0
        assert r['gain'][0] == pytest.approx(1.0, abs=0.05)      # 1 Hz: tracked
        assert r['overshoot'] < 0.25
    m, q = figures['mujoco'], figures['pinocchio']
    assert q['step_delay_ms'] == pytest.approx(m['step_delay_ms'], abs=0.1)
    assert q['bandwidth_hz'] == pytest.approx(m['bandwidth_hz'], rel=0.02)
    # the latency FIFO adds exactly its periods to the delay
    r0 = cb.twist_response('mujoco', latency_periods=0)
    print(f'without latency FIFO: step delay {r0["step_delay_ms"]:.2f} ms')
    assert m['step_delay_ms'] - r0['step_delay_ms'] == pytest.approx(3.0, abs=0.05)


@pytest.mark.parametrize('backend', BACKENDS)
@pytest.mark.parametrize('stiffness, damping', [(2e4, 50.0), (1e5, 200.0)])
def test_contact_force_is_stiffness_times_penetration(backend, stiffness, damping,
                                                       scenario_runs):
    speed = 0.05
    if stiffness == 2e4:
        r = scenario_runs[backend]['wall']              # the default wall
    else:
        r = cb.contact(backend, speed=speed, approach=0.7, hold=0.0,
                       contact_stiffness=stiffness, contact_damping=damping)
    pen, force = r['pen'], -r['contact'][:, 0]
    first = int(np.argmax(pen > 0))
    rows = pen > 2e-3
    assert rows.sum() > 100
    # contact starts when the 15 mm gap is closed (plus the latency and servo lag)
    assert 0.3 < first * 1e-3 < 0.32
    rel = force[rows] / (stiffness * pen[rows]) - 1
    rel_kd = force[rows] / (stiffness * pen[rows] + damping * speed) - 1
    print(f'\n{backend} K={stiffness:g}: final penetration {pen[-1] * 1e3:.2f} mm, force '
          f'{force[-1]:.1f} N; |F/(K p) - 1| <= {np.abs(rel).max():.3f}, '
          f'|F/(K p + D v) - 1| <= {np.abs(rel_kd).max():.4f}; FT residual '
          f'{np.abs(r["residual"]).max():.1e}')
    assert np.abs(rel).max() < 0.10
    assert np.abs(rel_kd).max() < 0.03
    np.testing.assert_allclose(r['contact'][rows][:, 1:3], 0.0, atol=1e-6 * force.max())
    assert np.abs(r['residual']).max() < 1e-3 * force.max()   # the FT sensor sees it


def test_backends_agree_in_free_motion_and_contact(scenario_runs):
    cf = cb.compare({b: scenario_runs[b]['free'] for b in BACKENDS})
    cw = cb.compare({b: scenario_runs[b]['wall'] for b in BACKENDS})
    print(f'\nRMSE free: {cf}\nRMSE contact: {cw}')
    assert cf['pos_mm'] < 1e-6 and cf['joints_mrad'] < 1e-6 and cf['att_mrad'] < 1e-3
    assert cw['pos_mm'] < 0.01 and cw['joints_mrad'] < 0.01
    peak = np.abs(scenario_runs['mujoco']['wall']['contact'][:, 0]).max()
    assert peak > 300
    assert cw['force_n'] < 0.01 * peak


def test_workspace_box_clips_and_counts():
    p = ArmPlant.from_params(contact_enabled=False, workspace_max=(1.45, 1.2, 2.2))
    cmd = np.array([0.2, 0.0, 0.05, 0.0, 0.0, 0.0])
    clipped = 0
    for _ in range(800):
        p.step(cmd)
        sp, _ = p.setpoint_pose()
        assert sp[0] <= 1.45 + 1e-12
        clipped += sp[0] == 1.45
    pos, _ = p.tcp_pose()
    print(f'\nworkspace clipped {p.limit_events["workspace"]} steps; x {pos[0]:.6f} m, '
          f'z {pos[2]:.4f} m')
    assert p.limit_events['workspace'] == clipped > 200
    assert pos[0] == pytest.approx(1.45, abs=1e-4)
    assert pos[2] == pytest.approx(1.5 + 0.05 * 0.8, abs=1e-3)   # the free axis moved on


def test_joint_speed_and_position_limits_clip_and_count():
    p = ArmPlant.from_params(contact_enabled=False)
    a6 = p.joint_names.index('joint_a6')
    fast = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 8.0])      # 8 rad/s about z: A6 alone
    for _ in range(300):
        p.step(fast)
    speed = abs(p.joint_velocities()[a6])
    print(f'\nA6 speed {speed:.3f} rad/s (limit {p.description.velocity_limit[a6]:.3f}); '
          f'events {p.limit_events}')
    assert p.limit_events['joint_velocity'] >= 299
    assert speed == pytest.approx(p.joint_velocity_limit[a6], rel=0.01)
    np.testing.assert_allclose(p.tcp_twist()[5], speed, rtol=1e-3)
    # tilt about world y until A5 reaches its range end
    p = ArmPlant.from_params(contact_enabled=False)
    a5 = p.joint_names.index('joint_a5')
    tilt = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    for _ in range(1500):
        p.step(tilt)
    top = p.joint_upper[a5] - p.joint_margin
    print(f'A5 {math.degrees(p.joint_positions()[a5]):.2f} deg (limit '
          f'{math.degrees(top):.2f}); events {p.limit_events}')
    assert p.limit_events['joint_position'] > 100
    assert p.joint_positions()[a5] <= top + 1e-4
    assert abs(p.joint_velocities()[a5]) < 1e-3            # stopped there
    # the other way, through the wrist singularity (A5 = 0): damped, counted, bounded
    p = ArmPlant.from_params(contact_enabled=False)
    peak = 0.0
    for _ in range(1700):
        p.step(-tilt)
        peak = max(peak, float(np.max(np.abs(p.joint_velocities()) / p.joint_velocity_limit)))
    print(f'through A5 = 0: A5 {math.degrees(p.joint_positions()[a5]):.2f} deg, peak joint '
          f'speed {peak:.2f} of the limit; events {p.limit_events}')
    assert p.limit_events['singularity'] > 50
    assert p.joint_positions()[a5] < 0 and peak < 1.05


@pytest.mark.parametrize('backend', BACKENDS)
def test_vibration_joint_speed_within_motor(backend):
    """Seed 002's vibration scenario on A3 (±50° every step; PD P=200, D=2 on the voltage),
    then a saturated 50° slew: the joint never outruns the motor."""
    vib = cb.vibration(backend, 200.0, 2.0, 'alternate', duration=0.3)
    slew = cb.vibration(backend, 2e4, 2.0, 'slew', duration=1.0)
    print(f'\n{backend}: vibration max |qd| {vib["max_speed"]:.3f} rad/s, slew '
          f'{slew["max_speed"]:.3f} rad/s; no-load {vib["no_load"]:.3f}, braking bound '
          f'{vib["brake_bound"]:.3f}; slew |V| {slew["max_voltage"]:.0f} V, |i| '
          f'{slew["max_current"]:.1f} A')
    assert vib['max_speed'] < vib['no_load']
    assert vib['max_current'] <= vib['i_max'] + 1e-9 and vib['max_voltage'] <= vib['v_max']
    assert 0.9 * slew['no_load'] < slew['max_speed'] <= slew['brake_bound']
    assert slew['max_voltage'] == pytest.approx(slew['v_max'])
    assert slew['max_current'] <= slew['i_max'] + 1e-9
    assert slew['excursion'] == pytest.approx(math.radians(50), abs=math.radians(0.5))


def test_set_velocity_starts_without_transient():
    tw = np.array([0.05, 0.0, 0.02, 0.0, 0.1, 0.1])
    for backend in BACKENDS:
        p = ArmPlant.from_params(backend=backend, contact_enabled=False)
        p.set_velocity(tw)
        dev = 0.0
        for _ in range(200):
            p.step(tw)
            dev = max(dev, np.abs(p.tcp_twist() - tw).max())
        assert dev < 1e-3 * np.linalg.norm(tw)
    with pytest.raises(ValueError, match='set_velocity'):
        p.set_velocity([0, 0, 0, 0, 0, 20.0])


@pytest.mark.parametrize('kw, name', [
    (dict(backend='bullet'), 'backend'),
    (dict(mockup_mass=-1), 'mockup_mass'),
    (dict(substeps=0), 'substeps'),
    (dict(initial_position=(0.5, 0, 1.5)), 'initial_position'),      # outside the box
    (dict(latency_periods=-1), 'latency_periods'),
    (dict(workspace_min=(2, 0, 0)), 'workspace'),
    (dict(workspace_min=(2.4, 0, 0)), 'workspace_min'),               # min >= max
    (dict(initial_orientation=(0, 0, 0, 0)), 'initial_orientation'),
    (dict(mockup_inertia=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 5.0]), 'mockup_inertia'),
    (dict(bogus=1), 'bogus'),
])
def test_bad_parameters_refused_by_the_config(kw, name):
    with pytest.raises(ParameterError, match=name):
        ArmConfig.from_values(kw)


@pytest.mark.parametrize('kw, name', [
    (dict(contact_position=1.6), 'contact_position'),        # inside the mock-up at start
    (dict(initial_position=(2.25, 0, 1.5)), 'not reachable'),
    (dict(servo_kp=[1e7] * 6), 'servo'),
    (dict(servo_kp=[0.0] * 6), 'servo_kp > 0'),
    (dict(servo_bandwidth=200.0), 'bandwidth'),
    (dict(joint_lower=[0.0] * 6, joint_upper=[0.01] * 6), 'joint_lower'),
    (dict(joint_upper=[1.0] * 6), 'initial_position'),      # the IK solution is outside
])
def test_bad_parameters_refused_by_the_plant(kw, name):
    """What needs the model: the wall, the IK, the servo loop, the description's limits."""
    ArmConfig.from_values(kw)
    with pytest.raises(ValueError, match=name):
        ArmPlant.from_params(**kw)


def test_default_seed_is_the_flange_down_posture():
    assert ArmConfig().initial_joints == FLANGE_DOWN


@pytest.mark.parametrize('backend', BACKENDS)
def test_step_rate(backend):
    p = ArmPlant.from_params(backend=backend)
    tw = np.array([0.05, 0, 0, 0, 0, 0])
    p.set_velocity(tw)
    n = 1000
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        p.step(tw)
    wall, cpu = n / (time.perf_counter() - t0), n / (time.process_time() - c0)
    print(f'\nArmPlant[{backend}].step: {cpu:.0f} steps/s CPU time ({wall:.0f} wall, the '
          f'machine shared), T = 1 ms, substeps {p.substeps}, in contact: '
          f'{p.contact_penetration()[1]} corners')
    rate = cpu              # this process's own speed, not what other jobs leave of it
    assert p.contact_penetration()[1] == 4
    assert rate > 300


@pytest.mark.parametrize('backend', ['mujoco', 'pinocchio'])
def test_wall_stiffness_changes_during_a_run(backend):
    """set_contact: from the next period the wall pushes back with the new stiffness (the
    penetration barely changes in one period, so the force about doubles)."""
    p = ArmPlant.from_params(backend=backend)
    p.set_velocity([0.05, 0, 0, 0, 0, 0])
    for _ in range(450):                       # 15 mm gap at 0.05 m/s: pressed in by now
        p.step([0.05, 0, 0, 0, 0, 0])
    f1 = p.contact_wrench_world()[0]
    p.set_contact(4e4, 50.0)
    p.step([0.05, 0, 0, 0, 0, 0])
    f2 = p.contact_wrench_world()[0]
    assert f1 < -5.0, f1
    assert 1.6 * f1 > f2 > 2.4 * f1, (f1, f2)
    assert p.contact_stiffness == 4e4
