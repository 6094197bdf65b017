"""servicer_arm's step: the capture controller on the facility's measured poses. Pure.

Per step k: the client's pose (``satellite/pose``: its rendered COM pose, the client's
base frame = the world) and the servicer bus's (``servicer/satellite/pose``, in the
servicer's base frame ``hall.SERVICER_BASE``) give the client in the bus frame,
X_bc = X_wb⁻¹·X_wc; ``PoseCamera`` adds the camera's noise, latency and frame rate; the
orbit's ``CaptureController`` plans on it and the arm's encoders (``servicer/arm/state``):
tracker, rate-limited approach, IK, the fingers. Its targets q_d, s_d and the phase are the
command of the next period (``servicer/arm/command``); the LWR's own joint controller in
the plant turns them into torques (``capture.ArmTorques``), and the plant grasps on
``close``.
The kinematics are the facility's: the LWR base on the servicer's sensor
(``hall.SENSOR_TO_BASE``), the bus COM ``bus_com`` in that sensor frame, the handle on the
client mock-up (``hall.default_handle``) relative to its COM ``mockup_com``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from oossim_ros.blocks.robot.arm.description import rpy_matrix
from oossim_ros.blocks.servicer.capture import CaptureController, CaptureParameters, PoseCamera
from oossim_ros.blocks.servicer.hall import SERVICER_BASE, default_handle
from oossim_ros.blocks.servicer.hall_plant import arm_mount
from oossim_ros.blocks.servicer.orbit import OrbitModel
from oossim_ros.wire import topics as t

NAMESPACE = t.SERVICER
CLIENT_POSE = t.SAT_POSE
BUS_POSE = t.within(NAMESPACE, t.SAT_POSE)
ARM_STATE = t.within(NAMESPACE, t.ARM_STATE)
ARM_COMMAND = t.within(NAMESPACE, t.ARM_COMMAND)


def se3(pose_fields) -> pin.SE3:
    """PoseStamped's fields (x y z qx qy qz qw) as an SE3."""
    x, y, z, qx, qy, qz, qw = pose_fields
    return pin.XYZQUATToSE3(np.array([x, y, z, qx, qy, qz, qw], float))


def facility_orbit(mockup_com, mockup_size, bus_com, **masses) -> OrbitModel:
    """The orbit model with the facility's geometry: handle and arm mount from the hall
    (bus frame: S axes at the bus COM; client frame: S axes at the mock-up COM)."""
    xyz, rpy = default_handle(mockup_size)
    handle_in_s = pin.SE3(rpy_matrix(rpy), np.asarray(xyz, float))
    com = pin.SE3(np.eye(3), np.asarray(mockup_com, float))
    return OrbitModel(handle=com.actInv(handle_in_s), arm_mount=arm_mount(bus_com), **masses)


class ServicerArmStep:
    def __init__(self, p: dict):
        self.p = p
        self.phase = 0
        self.orbit = facility_orbit(p['mockup_com'], p['mockup_size'], p['bus_com'])
        dt = p['control_period']
        self.params = CaptureParameters(dt=dt, approach_speed=p['approach_speed'],
                                        insert_speed=p['insert_speed'],
                                        tracker_alpha=p['tracker_alpha'])
        latency = int(round(p['camera_latency'] / dt))
        frames = max(1, int(round(p['camera_period'] / dt)))
        self._camera_steps = (latency, frames)
        self.camera = PoseCamera(p['camera_noise_position'], p['camera_noise_angle'], latency,
                                 frames, p['seed'])
        xyz, rpy = SERVICER_BASE
        self.servicer_base = pin.SE3(rpy_matrix(rpy), np.asarray(xyz, float))
        self.controller: CaptureController | None = None

    def counters(self) -> dict[str, int]:
        return {'phase': self.phase}

    def step(self, k: int, v: dict) -> dict:
        state = np.asarray(v[ARM_STATE.name], float)
        q, dq, s, ds = state[:7], state[7:14], state[14:16], state[16:18]
        if self.controller is None:          # q_d starts at the arm's first measured q
            latency, frames = self._camera_steps
            self.controller = CaptureController(
                self.orbit, q, self.p['rest_joints'], self.params, latency_steps=latency,
                frame_steps=frames)
        ctl = self.controller
        if state[18] > 0.5 and ctl.phase != 'stabilise':
            ctl.on_grasped()
        bus = self.servicer_base * se3(v[BUS_POSE.name])
        client_in_bus = bus.actInv(se3(v[CLIENT_POSE.name]))
        ctl.plan(q, dq, self.camera.measure(client_in_bus))
        phase = CaptureController.PHASES.index(ctl.phase)
        self.phase = phase
        return {ARM_COMMAND: [*ctl.q_d.tolist(), ctl.s_d, ctl.s_d, float(phase)]}
