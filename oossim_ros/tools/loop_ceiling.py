"""The loop's ceiling: the same per-step computation as the node graph (default
scenario: arm plant, channel observer), with the pure modules called directly in one
Python loop (no ROS). Prints steps per second."""

from __future__ import annotations

import argparse
import time

import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.arm.plant import ArmPlant
from oossim_ros.blocks.robot.carrier import CarrierPlant
from oossim_ros.blocks.delay.delay_line import DelayModel
from oossim_ros.blocks.ft_sensor.compensation import FtCompensation
from oossim_ros.blocks.passivity.controller import PassivityController
from oossim_ros.blocks.satellite.rigid_body import RigidBody
from oossim_ros.blocks.twist_transport import com_to_sensor, sensor_to_com


def ceiling_steps_per_second(steps: int = 3000, period: float = 1e-3,
                             plant_kind: str = 'arm') -> float:
    twist0 = np.array([0.05, 0, 0, 0, 0, 0])
    plant = (ArmPlant if plant_kind == 'arm' else CarrierPlant).from_params(
        control_period=period, contact_position=1.665, initial_position=(1.35, 0, 1.5))
    plant.set_velocity(twist0)
    ft = FtCompensation(100.0, [0, 0, -0.3], np.eye(3) * 6.0, [0, 0, -9.81], True, 0.2, 0.02)
    body = RigidBody(100.0, np.eye(3) * 6.0, [1.35, 0, 1.2], [1, 0, 0, 0], twist0)
    delay = DelayModel.from_params(control_period=period)
    pc = PassivityController(period, 'standard', observer='channel')
    r_com = np.array([0, 0, -0.3])
    t0 = time.perf_counter()
    for _ in range(steps):
        _, q = plant.tcp_pose()
        R = rotation.to_matrix(q)
        twist = plant.tcp_twist()
        wrench = ft.contact_wrench(plant.flange_wrench(), R, twist, plant.tcp_acceleration())
        body.step(wrench, period)
        v1 = body.twist_world()
        v2 = pc.step(wrench, v1, delay.push(v1), sensor_to_com(twist, R @ r_com)).command
        plant.step(com_to_sensor(v2, R @ r_com))
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(prog='loop_ceiling')
    ap.add_argument('--steps', type=int, default=3000)
    ap.add_argument('--plant', choices=('arm', 'carrier'), default='arm')
    a = ap.parse_args()
    print(f'{ceiling_steps_per_second(a.steps, plant_kind=a.plant):.0f} steps/s')


if __name__ == '__main__':
    main()
