"""The facility hall as one MuJoCo model (blocks/servicer/hall.py): its content, the two FT
sensors against the closed forms (client mock-up weight, ``ArmPayload`` for the LWR) and the
gripper placed at the client's grasp bar."""

import numpy as np
import pytest

from oossim_ros.blocks.ft_sensor.arm_payload import ArmPayload
from oossim_ros.blocks.robot.arm.description import FLANGE_DOWN, GRAVITY, ArmDescription
from oossim_ros.blocks.servicer.hall import Hall
from oossim_ros.blocks.servicer.mujoco_world import GraspGeometry

G = np.array(GRAVITY)
CLIENT_Q = np.array(FLANGE_DOWN) + np.array([0.2, -0.1, 0.15, 0.3, -0.2, 0.4])
SERVICER_Q = np.array(FLANGE_DOWN) + np.array([-0.15, 0.1, -0.2, -0.25, 0.3, -0.5])
ARM_Q = np.array([0.3, 0.7, -0.2, -1.0, 0.4, 0.8, 0.1, 0.02, 0.03])
ARM_Q0 = np.array([0.0, -0.6, 0.0, 1.2, 0.0, 0.9, 0.0])   # IK start: elbow toward the client


@pytest.fixture(scope='module')
def hall():
    return Hall()


def rel(a, b):
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


def test_content(hall):
    m = hall.model
    assert m.njnt == 6 + 6 + 7 + 2 and m.nq == m.nv == 21
    assert not np.any(m.jnt_type == 0)                        # no free joint
    assert m.nsensor == 4 and m.nu == 9
    assert set(sum(hall.sensors.values(), ())) == {m.sensor(i).name for i in range(4)}
    for r in Hall.ROBOTS:
        assert m.sensor(hall.sensors[r][0]).objid == m.site(hall.sites[r]).id
    np.testing.assert_allclose(m.opt.gravity, G)
    geoms = {m.geom(i).name for i in range(m.ngeom)}
    assert geoms == {'client/mockup_box', hall.bar_geom, *hall.pad_geoms}   # no wall
    assert m.body(hall.mockup_body).mass[0] == pytest.approx(ArmDescription().payload.mass)
    sensor_body = m.site_bodyid[m.site(hall.sites['servicer']).id]
    assert m.body_subtreemass[sensor_body] == pytest.approx(hall.orbit.arm.mass, rel=1e-12)
    bar = m.geom(hall.bar_geom)
    gg = GraspGeometry()
    np.testing.assert_allclose(bar.size, (gg.bar_half_length, gg.width / 2, gg.width / 2))
    np.testing.assert_allclose(bar.friction, gg.friction)
    # contact only pad–bar: contype/conaffinity pairs
    ct, ca = m.geom_contype, m.geom_conaffinity
    pairs = {(m.geom(a).name, m.geom(b).name) for a in range(m.ngeom) for b in range(a + 1, m.ngeom)
             if (ct[a] & ca[b]) or (ct[b] & ca[a])}
    assert pairs == {(hall.bar_geom, p) for p in hall.pad_geoms}


def test_static_sensors(hall):
    hall.set_joints(CLIENT_Q, SERVICER_Q, ARM_Q)
    hall.hold()
    d = hall.data
    assert d.ncon == 0 and np.max(np.abs(d.qacc)) < 1e-8
    # servicer: the LWR's weight, ArmPayload at the same mount and the site's attitude
    r_ws = hall.sensor_attitude('servicer')
    ours = ArmPayload(hall.orbit.arm, hall.sensor_to_base).gravity_wrench(ARM_Q, r_ws)
    e_s = rel(hall.sensor_wrench('servicer'), ours)
    # client: the mock-up's weight, torque com × f about S
    pay = ArmDescription().payload
    r_wc = hall.sensor_attitude('client')
    f = pay.mass * r_wc.T @ G
    weight = np.concatenate((f, np.cross(pay.com, f)))
    e_c = rel(hall.sensor_wrench('client'), weight)
    print(f'servicer rel {e_s:.2e} (|f| {np.linalg.norm(ours[:3]):.2f} N, '
          f'|τ| {np.linalg.norm(ours[3:]):.2f} N·m), client rel {e_c:.2e} '
          f'(|τ| {np.linalg.norm(weight[3:]):.1f} N·m)')
    assert e_s < 1e-6 and e_c < 1e-6
    assert np.linalg.norm(weight[3:]) > 10.0 and np.linalg.norm(ours[3:]) > 1.0   # tilted


def test_servicer_sensor_with_the_flange_moving(hall):
    """Both KR-120s and the arm moving and accelerating (mj_inverse's forces of a random
    q̇, q̈): the servicer's sensor equals ArmPayload.reaction_wrench of the arm on the
    sensor frame's own motion (MuJoCo's reading on the massless mock-up body was off by
    N·m here: the site sits on the LWR base)."""
    import mujoco
    from oossim_ros.blocks.servicer.hall_plant import HallRobot
    rng = np.random.default_rng(4)
    m, d = hall.model, hall.data
    view = HallRobot(hall, 'servicer', ((0, 0, 0), (0, 0, 0)))      # world axes
    pay = ArmPayload(hall.orbit.arm, hall.sensor_to_base)
    joints = np.concatenate((hall.arm, hall.fingers))
    worst = 0.0
    for _ in range(3):
        hall.set_joints(CLIENT_Q, SERVICER_Q + rng.uniform(-0.2, 0.2, 6),
                        np.concatenate((rng.uniform(-1, 1, 7), [0.03, 0.03])))
        d.qvel[:] = rng.uniform(-0.2, 0.2, m.nv)
        d.qacc[:] = rng.uniform(-1.0, 1.0, m.nv)
        mujoco.mj_inverse(m, d)
        d.qfrc_applied[:] = d.qfrc_inverse
        mujoco.mj_forward(m, d)
        ours = pay.reaction_wrench(d.qpos[joints], d.qvel[joints], d.qacc[joints],
                                   view.tcp_twist(), view.tcp_acceleration(),
                                   view.sensor_pose()[1], m.opt.gravity)
        worst = max(worst, rel(view.flange_wrench(), ours))
    print(f'moving flange rel {worst:.1e}')
    assert worst < 1e-9


def test_gripper_at_bar(hall):
    hall.set_joints(FLANGE_DOWN, FLANGE_DOWN, np.concatenate((ARM_Q0, [0.03, 0.03])))
    q, err = hall.reach_handle(ARM_Q0)
    pt, rt = hall.site_pose(hall.tcp_site)
    ph, rh = hall.site_pose(hall.handle_site)
    print(f'IK q {np.round(q, 3)}, |e| {err:.1e}')
    assert np.linalg.norm(pt - ph) < 1e-9 and np.linalg.norm(rt - rh) < 1e-9
    assert hall.contacts() == []                              # fingers open: no contact
    s = GraspGeometry().width / 2 - 5e-4                      # pads 0.5 mm into the bar
    hall.set_joints(arm_q=np.concatenate((q, [s, s])))
    pairs = {tuple(sorted(p)) for p in hall.contacts()}
    assert pairs == {tuple(sorted((hall.bar_geom, p))) for p in hall.pad_geoms}
    assert np.all(hall.data.contact.dist[:hall.data.ncon] < 0)
