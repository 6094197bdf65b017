"""The capture of ``capture.py`` closed around the MuJoCo world, with the grasp in MuJoCo.

Pure module (numpy + Pinocchio + mujoco). ``capture.run_capture`` (the same camera,
tracker, approach, DLS-IK, closure test, stabilisation and figures) runs with
``simulator=`` a factory of ``MujocoSimulator``: ``OrbitSimulator``'s interface (``q``,
``v`` as Pinocchio state, ``time``, ``step(u)``, ``close_grasp()``, ``grasped``,
``constraint_wrench``, ``constraint_error``, ``grasp_misalignment``, ``momentum()``,
``kinetic_energy()``, ``data`` a Pinocchio data for the loop's forward kinematics) on a
``MujocoWorld``. The controller still takes its gripper Jacobian / mass matrix from the
Pinocchio model of the servicer at the encoder values (what the real controller knows).

Grasp (``grasp=``):

* ``'weld'``: on closure the MuJoCo weld ``grasp`` (gripper_base–client) is activated at the
  current relative pose (``MujocoWorld.close_weld``); the pads also touch the bar.
* ``'contact'``: no weld; on closure the gripper switches to force mode, both fingers pushed
  closed with ``grip_force`` (≤ the 80 N limit) and only the pad–bar contact with friction
  holds the client.

``constraint_error``: the slip, log6 of (handle in the TCP frame at closure)⁻¹·(now);
``constraint_wrench``: what the gripper applies to the client (TCP frame). ``compare``:
the same scenario in Pinocchio and MuJoCo, base pose difference over time.
``main()``: ``.venv/bin/python -m oossim_ros.blocks.servicer.mujoco_capture``;
figures: docs/servicer.md#mujoco-capture
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from oossim_ros.blocks.servicer.capture import (CaptureParameters, CaptureResult,
                                                CaptureScenario, run_capture)
from oossim_ros.blocks.servicer.mujoco_world import GraspGeometry, MujocoWorld
from oossim_ros.blocks.servicer.orbit import OrbitModel, OrbitSimulator

GRASPS = ('weld', 'contact')
# the stabilisation's angular damper on J·q̇ lowered from 50 to 20 N·m·s/rad: with MuJoCo's
# soft weld (time constant ≥ 2 timesteps) the 1 kHz sampled 50 N·m·s/rad damper on the
# light wrist (joint 7) saturates it in a limit cycle (1.5 °/s relative rate left at
# capture + 5 s); with 20 both worlds settle (docs/servicer.md#mujoco-capture)
MUJOCO_PARAMETERS = CaptureParameters(relative_damping=(200.0, 20.0))


def _pose_delta(p0, r0, p, r) -> np.ndarray:
    """log6 of (p0, r0)⁻¹·(p, r): [translation in the first frame, rotation vector]."""
    return pin.log6(pin.SE3(r0, p0).actInv(pin.SE3(r, p))).vector


class MujocoSimulator:
    """``OrbitSimulator``'s interface on a ``MujocoWorld`` (joint limits off, as the
    Pinocchio reference). Records the bus pose every ``record_every`` steps and the slip
    (handle in the TCP frame relative to closure) every step after closure."""

    def __init__(self, orbit: OrbitModel, q0, v0, *, dt: float = 1e-3, grasp: str = 'weld',
                 grip_force: float = 80.0, geometry: GraspGeometry = GraspGeometry(),
                 record_every: int = 10):
        if grasp not in GRASPS:
            raise ValueError(f'grasp must be one of {GRASPS}')
        self.orbit = orbit
        self.world = MujocoWorld(orbit, timestep=dt, joint_limits=False, grasp=geometry)
        self.world.set_state(q0, v0)
        self.data = orbit.model.createData()
        self.dt = float(dt)
        self.grasp = grasp
        self.grip_force = float(grip_force)
        self.record_every = int(record_every)
        self.time = 0.0
        self.grasped = False
        self.grasp_misalignment = None
        self.constraint_wrench = np.zeros(6)
        self.constraint_error = np.zeros(6)
        self.q, self.v = self.world.state()
        self._k = 0
        self._closure = None
        self.bus_poses: list[tuple[float, np.ndarray]] = [(0.0, self.q[orbit.bus_q].copy())]
        self.slip: list[tuple[float, np.ndarray]] = []

    def close_grasp(self) -> None:
        pin.framesForwardKinematics(self.orbit.model, self.data, self.q)
        o = self.orbit
        self.grasp_misalignment = pin.log6(
            self.data.oMf[o.handle_frame].actInv(self.data.oMf[o.tcp_frame])).vector.copy()
        self._closure = self.world.handle_in_tcp()
        if self.grasp == 'weld':
            self.world.close_weld()
        self.grasped = True
        self.capture_time = self.time

    def step(self, tau_actuated) -> None:
        u = np.array(tau_actuated, float)
        if self.grasped and self.grasp == 'contact':
            u[7:] = -self.grip_force                  # force mode: both fingers closing
        self.world.step(u)
        self.time += self.dt
        self._k += 1
        self.q, self.v = self.world.state()
        if self.grasped:
            self.constraint_wrench = self.world.grasp_wrench()
            self.constraint_error = _pose_delta(*self._closure, *self.world.handle_in_tcp())
            self.slip.append((self.time - self.capture_time, self.constraint_error.copy()))
        if self._k % self.record_every == 0:
            self.bus_poses.append((self.time, self.q[self.orbit.bus_q].copy()))

    def momentum(self):
        return self.world.momentum()

    def kinetic_energy(self) -> float:
        return self.orbit.kinetic_energy(self.data, self.q, self.v)


class RecordingSimulator(OrbitSimulator):
    """The Pinocchio reference, recording the bus pose as ``MujocoSimulator`` does."""

    def __init__(self, *args, record_every: int = 10, **kwargs):
        super().__init__(*args, **kwargs)
        self.record_every = int(record_every)
        self._k = 0
        self.bus_poses = [(0.0, self.q[self.orbit.bus_q].copy())]

    def step(self, tau_actuated) -> None:
        super().step(tau_actuated)
        self._k += 1
        if self._k % self.record_every == 0:
            self.bus_poses.append((self.time, self.q[self.orbit.bus_q].copy()))


def _built(factory):
    """``factory`` and the list of the simulators it builds."""
    built = []

    def make(*args, **kwargs):
        sim = factory(*args, **kwargs)
        built.append(sim)
        return sim
    return make, built


def run_mujoco_capture(scenario: CaptureScenario = CaptureScenario(),
                       params: CaptureParameters = MUJOCO_PARAMETERS, *,
                       grasp: str = 'weld', grip_force: float = 80.0,
                       geometry: GraspGeometry | None = None, orbit: OrbitModel | None = None,
                       record_every: int = 10) -> tuple[CaptureResult, MujocoSimulator]:
    """``capture.run_capture`` on the MuJoCo world; (its result, the simulator)."""
    geometry = GraspGeometry(width=params.handle_width) if geometry is None else geometry

    def factory(orb, q0, v0, dt=1e-3):
        return MujocoSimulator(orb, q0, v0, dt=dt, grasp=grasp, grip_force=grip_force,
                               geometry=geometry, record_every=record_every)

    make, built = _built(factory)
    result = run_capture(scenario, params, orbit, record_every, simulator=make)
    return result, built[0]


def run_pinocchio_capture(scenario: CaptureScenario = CaptureScenario(),
                          params: CaptureParameters = MUJOCO_PARAMETERS, *,
                          orbit: OrbitModel | None = None, record_every: int = 10
                          ) -> tuple[CaptureResult, RecordingSimulator]:
    """``capture.run_capture`` as it is (Pinocchio), recording the bus pose."""
    make, built = _built(lambda *a, **k: RecordingSimulator(*a, record_every=record_every, **k))
    result = run_capture(scenario, params, orbit, record_every, simulator=make)
    return result, built[0]


@dataclass
class Slip:
    """Drift of the handle in the TCP frame after closure: max over the window and at its
    end (mm, deg)."""

    max_mm: float
    max_deg: float
    end_mm: float
    end_deg: float


def slip(sim: MujocoSimulator, window: float = 5.0) -> Slip:
    e = np.array([s for t, s in sim.slip if t <= window + 1e-9])
    if e.size == 0:
        return Slip(math.nan, math.nan, math.nan, math.nan)
    mm = 1e3 * np.linalg.norm(e[:, :3], axis=1)
    deg = np.degrees(np.linalg.norm(e[:, 3:], axis=1))
    return Slip(float(mm.max()), float(deg.max()), float(mm[-1]), float(deg[-1]))


def base_pose_difference(a, b) -> np.ndarray:
    """Rows (t, mm, deg) of the bus pose difference of two recordings at their common
    sample times."""
    tb = {round(t, 6): q for t, q in b.bus_poses}
    rows = []
    for t, qa in a.bus_poses:
        qb = tb.get(round(t, 6))
        if qb is None:
            continue
        pa, pb = pin.XYZQUATToSE3(qa), pin.XYZQUATToSE3(qb)
        rows.append((t, 1e3 * np.linalg.norm(pa.translation - pb.translation),
                     math.degrees(np.linalg.norm(pin.log3(pa.rotation.T @ pb.rotation)))))
    return np.array(rows)


def compare(scenario: CaptureScenario = CaptureScenario(),
            params: CaptureParameters = MUJOCO_PARAMETERS, grasp: str = 'weld'):
    """(Pinocchio result, MuJoCo result, MuJoCo simulator, base pose difference rows)."""
    ref, ref_sim = run_pinocchio_capture(scenario, params)
    res, sim = run_mujoco_capture(scenario, params, grasp=grasp)
    return ref, res, sim, base_pose_difference(sim, ref_sim)


def _print(name: str, r: CaptureResult, sim: MujocoSimulator | None, after: float) -> None:
    deg = math.degrees
    print(f'--- {name}')
    print(f'captured {r.captured} at t = {r.capture_time:.3f} s; phases from '
          + ', '.join(f'{k} {v:.3f}' for k, v in r.phase_times.items()) + ' s')
    print(f'misalignment at closure {1e3 * np.linalg.norm(r.misalignment[:3]):.2f} mm, '
          f'{deg(np.linalg.norm(r.misalignment[3:])):.3f} deg')
    print(f'relative rate {deg(r.relative_rate_capture):.3f} deg/s at capture, '
          f'{deg(r.relative_rate_after):.1e} deg/s at capture + {after:.0f} s, '
          f'< 0.1 deg/s from capture + {r.settle_time:.2f} s')
    print(f'peak grasp force {r.peak_force:.2f} N, torque {r.peak_torque:.2f} N·m')
    print(f'momentum drift (max over the run): |Δp| {r.linear_drift:.1e} N·s of '
          f'{r.linear_momentum:.3f} ({r.linear_drift / r.linear_momentum:.1e}), '
          f'|ΔL_G| {r.angular_drift:.1e} N·m·s of {r.angular_momentum:.3f} '
          f'({r.angular_drift / r.angular_momentum:.1e})')
    if sim is not None:
        s = slip(sim, after)
        print(f'slip over {after:.0f} s: max {s.max_mm:.3f} mm, {s.max_deg:.3f} deg; at the end '
              f'{s.end_mm:.3f} mm, {s.end_deg:.3f} deg')
    print(f'{r.steps} steps in {r.wall_time:.1f} s wall')


def main() -> None:
    """The figures of docs/servicer.md#mujoco-capture (ideal camera scenario, both worlds
    with ``MUJOCO_PARAMETERS``)."""
    scenario, params = CaptureScenario(), MUJOCO_PARAMETERS
    ref, ref_sim = run_pinocchio_capture(scenario, params)
    _print('Pinocchio (orbit.py, 6-D constraint)', ref, None, scenario.after_capture)
    for grasp in GRASPS:
        res, sim = run_mujoco_capture(scenario, params, grasp=grasp)
        _print(f'MuJoCo, grasp = {grasp}', res, sim, scenario.after_capture)
        d = base_pose_difference(sim, ref_sim)
        for label, sel in (('before capture', d[:, 0] <= min(res.capture_time,
                                                              ref.capture_time)),
                           ('whole run', d[:, 0] >= 0.0)):
            if sel.any():
                print(f'bus pose MuJoCo - Pinocchio, {label} (to t = {d[sel, 0].max():.2f} s):'
                      f' max {d[sel, 1].max():.2e} mm, {d[sel, 2].max():.2e} deg')
        print(f'capture time MuJoCo - Pinocchio {res.capture_time - ref.capture_time:+.3f} s')


if __name__ == '__main__':
    main()
