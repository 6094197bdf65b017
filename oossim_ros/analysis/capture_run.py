"""A capture run of the graph (scenario capture): its series, its orbit reference, its figures.

Pure (numpy + Pinocchio + MuJoCo, no ROS imports). ``facility_series`` maps the per-step
topics (a bag's, or ``runner.pure_loop.run_pure``'s) to the series of ``analysis.capture``, in the
hall's world frame: the client is the rendered ``satellite/*`` (its base frame is the
world), the bus the rendered ``servicer/satellite/*`` moved by the servicer's base
placement (``hall.SERVICER_BASE``), the arm ``servicer/arm/state``, the grasp wrench the
client's compensated FT wrench ``ft_sensor/wrench`` (what the gripper exerts on it).
``orbit_reference`` runs the same capture in orbit (``capture.run_capture`` from the run's
start state, same controller settings); ``mujoco_momentum`` is MuJoCo's own momentum of
the same states (a free-floating ``MujocoWorld``), the check of the analysis's.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from oossim_ros.analysis import capture as cap
from oossim_ros.blocks.robot.arm.description import rpy_matrix
from oossim_ros.blocks.servicer import capture as servicer_capture
from oossim_ros.blocks.servicer.arm_step import facility_orbit
from oossim_ros.blocks.servicer.hall import SERVICER_BASE
from oossim_ros.blocks.servicer.hall_plant import ARM_PERIOD
from oossim_ros.blocks.servicer.impedance import JointImpedance
from oossim_ros.blocks.servicer.orbit import OrbitModel
from oossim_ros.wire import topics as t
from oossim_ros.wire.topics import SERVICER

TOPICS = (t.SAT_POSE, t.SAT_TWIST, t.within(SERVICER, t.SAT_POSE),
          t.within(SERVICER, t.SAT_TWIST), t.within(SERVICER, t.ARM_STATE), t.FT_WRENCH)


def _base() -> pin.SE3:
    xyz, rpy = SERVICER_BASE
    return pin.SE3(rpy_matrix(rpy), np.asarray(xyz, float))


def orbit_of(params: dict) -> OrbitModel:
    """The orbit model of a run: the facility's geometry, the rendered bodies' inertias."""
    arm, client = params['servicer_arm'], params['satellite_dynamics']
    bus = params['servicer/satellite_dynamics']
    return facility_orbit(arm['mockup_com'], arm['mockup_size'], arm['bus_com'],
                          servicer_mass=bus['mass'], servicer_inertia=bus['inertia'],
                          client_mass=client['mass'], client_inertia=client['inertia'])


def _pose(position, quat_wxyz) -> pin.SE3:
    return pin.SE3(pin.Quaternion(*np.asarray(quat_wxyz, float)).normalized().matrix(),
                   np.asarray(position, float))


def start_state(params: dict, orbit: OrbitModel) -> tuple[np.ndarray, np.ndarray]:
    """(q0, v0) of the orbit model at the run's start (world = the client's base frame)."""
    base = _base()
    client, bus = params['satellite_dynamics'], params['servicer/satellite_dynamics']
    arm = np.asarray(params['robot_plant']['arm_initial_joints'], float)
    x_bus = base * _pose(bus['initial_position'], bus['initial_orientation'])
    x_client = _pose(client['initial_position'], client['initial_orientation'])
    q0 = orbit.configuration(x_bus, arm[:7], arm[7:9], x_client)
    r = base.rotation
    tw = np.asarray(bus['initial_twist'], float)
    v0 = orbit.velocity(q0, np.concatenate((r @ tw[:3], r @ tw[3:])),
                        client_twist=np.asarray(client['initial_twist'], float))
    return q0, v0


def orbit_reference(params: dict, duration: float, record_every: int = 10):
    """The same capture in orbit: (CaptureResult, series), the controller set as
    servicer_arm and the LWR's are (camera, tracker, speeds; impedance and damping at
    ``ARM_PERIOD``), ``duration`` s at most."""
    a, plant = params['servicer_arm'], params['robot_plant']
    T = plant['control_period']
    scenario = servicer_capture.CaptureScenario(
        q_grasp=tuple(a['rest_joints']), after_capture=duration, max_time=duration,
        noise_position=a['camera_noise_position'], noise_angle=a['camera_noise_angle'],
        latency_steps=int(round(a['camera_latency'] / T)),
        frame_steps=max(1, int(round(a['camera_period'] / T))), seed=a['seed'])
    cp = servicer_capture.CaptureParameters(dt=T, approach_speed=a['approach_speed'],
                                            insert_speed=a['insert_speed'],
                                            tracker_alpha=a['tracker_alpha'],
                                            relative_damping=tuple(plant['arm_relative_damping']))
    orbit = orbit_of(params)
    recorder = cap._Recorder()
    result = servicer_capture.run_capture(
        scenario, cp, orbit, record_every=record_every, simulator=recorder,
        start=start_state(params, orbit), substeps=max(1, int(round(T / ARM_PERIOD))),
        impedance=JointImpedance(stiffness=np.asarray(plant['arm_joint_stiffness'], float),
                                 damping_ratio=plant['arm_joint_damping_ratio']))
    return result, recorder.sim.series()


def facility_series(data: dict[str, tuple[np.ndarray, np.ndarray]]) -> dict:
    """The series of ``analysis.capture`` from {topic name: (stamps ns, values)} of
    ``TOPICS``, on their common stamps."""
    stamps = None
    for topic in TOPICS:
        s = np.asarray(data[topic.name][0], np.int64)
        stamps = s if stamps is None else np.intersect1d(stamps, s)
    rows = {}
    for topic in TOPICS:
        s, v = data[topic.name]
        _, idx, _ = np.intersect1d(np.asarray(s, np.int64), stamps, return_indices=True)
        rows[topic.name] = np.asarray(v, float)[idx]
    base = _base()
    r = base.rotation
    out = {'t': stamps / 1e9}
    for body, pose, twist, move in (('client', t.SAT_POSE, t.SAT_TWIST, False),
                                    ('bus', t.within(SERVICER, t.SAT_POSE),
                                     t.within(SERVICER, t.SAT_TWIST), True)):
        p, tw = rows[pose.name], rows[twist.name]
        pos, quat = p[:, :3], p[:, [6, 3, 4, 5]]          # x y z qx qy qz qw -> w x y z
        if move:
            pos = pos @ r.T + base.translation
            quat = np.array([_wxyz(r @ _pose([0, 0, 0], q).rotation) for q in quat])
            tw = np.hstack((tw[:, :3] @ r.T, tw[:, 3:] @ r.T))
        out[f'{body}_position'], out[f'{body}_quaternion'], out[f'{body}_twist'] = pos, quat, tw
    arm = rows[t.within(SERVICER, t.ARM_STATE).name]
    out['joint_q'] = np.hstack((arm[:, :7], arm[:, 14:16]))
    out['joint_dq'] = np.hstack((arm[:, 7:14], arm[:, 16:18]))
    out['grasped'] = arm[:, 18] > 0.5
    out['wrench'] = rows[t.FT_WRENCH.name]
    return out


def _wxyz(r: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(r).coeffs()
    return np.array([w, x, y, z])


def from_pure(out: dict, period: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``runner.pure_loop.run_pure``'s output as {topic name: (stamps ns, values)}: row k is step k,
    stamp k·T."""
    period_ns = int(round(period * 1e9))
    return {tp.name: (np.arange(len(v), dtype=np.int64) * period_ns, v) for tp, v in out.items()}


def mujoco_momentum(orbit: OrbitModel, series: dict, samples) -> np.ndarray:
    """MuJoCo's own [p, L_G] (N·s, N·m·s) of the series' states at ``samples`` (indices),
    from a free-floating ``MujocoWorld`` of the orbit model set to each state."""
    from oossim_ros.blocks.servicer.mujoco_world import MujocoWorld
    world = MujocoWorld(orbit, grasp=None)
    out = []
    for k in samples:
        world.set_state(*cap.pinocchio_state(orbit, series, int(k)))
        m = world.momentum()
        out.append(np.concatenate((m.linear, m.angular)))
    return np.array(out)


def analyze(params: dict, data: dict, reference: bool = True, check_samples: int = 20) -> dict:
    """All the figures of a capture run: ``analysis.capture.analyze_capture`` against the
    orbit reference (with ``reference``), the momentum drift 10 s after the capture
    (facility and orbit), and MuJoCo's momentum against the analysis's (largest relative
    difference over ``check_samples`` samples)."""
    orbit = orbit_of(params)
    series = facility_series(data)
    ref = None
    if reference:
        _, ref = orbit_reference(params, float(series['t'][-1]))
    fig = cap.analyze_capture(orbit, series, ref, window=cap.AFTER_CAPTURE)
    fig['_t'] = series['t']
    tc = fig['capture']['time']
    mom = fig['momentum']
    fig['drift_10s'] = cap.momentum_drift(mom['p'], mom['L'], series['t'], tc, 10.0)
    if ref is not None:
        rm = cap.momentum_series(orbit, ref)
        rc = cap.capture_event(ref, orbit)
        fig['reference_capture'] = rc
        fig['reference_drift_10s'] = cap.momentum_drift(rm['p'], rm['L'], ref['t'],
                                                        rc['time'], 10.0)
        err = fig['pose_error']
        if not math.isnan(tc):
            sel = (err['t'] <= tc + 10.0 + 1e-9)
            fig['pose_error_10s'] = {b: {k: float(np.max(v[sel])) if sel.any() else math.nan
                                         for k, v in err[b].items()} for b in ('bus', 'client')}
    idx = np.linspace(0, len(series['t']) - 1, check_samples).astype(int)
    mj = mujoco_momentum(orbit, series, idx)
    ours = np.hstack((mom['p'][idx], mom['L'][idx]))
    scale = max(float(np.max(np.linalg.norm(ours[:, :3], axis=1))), 1e-12)
    scale_l = max(float(np.max(np.linalg.norm(ours[:, 3:], axis=1))), 1e-12)
    fig['mujoco_check'] = max(float(np.max(np.abs(mj[:, :3] - ours[:, :3]))) / scale,
                              float(np.max(np.abs(mj[:, 3:] - ours[:, 3:]))) / scale_l)
    return fig
