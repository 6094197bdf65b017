"""The loop's ceiling: the same per-step computation as the node graph, with the pure
modules called directly in one Python loop (no ROS). Prints steps per second."""

from __future__ import annotations

import argparse
import time

import numpy as np

from .. import rotation
from ..carrier_plant import CarrierPlant
from ..delay_line import delay_model_from_params
from ..ft_compensation import FtCompensation
from ..passivity import PassivityController
from ..rigid_body import RigidBody


def ceiling_steps_per_second(steps: int = 3000, period: float = 1e-3) -> float:
    twist0 = np.array([0.05, 0, 0, 0, 0, 0])
    plant = CarrierPlant(control_period=period)
    plant.set_velocity(twist0)
    ft = FtCompensation(100.0, [0, 0, -0.3], np.eye(3) * 6.0, [0, 0, -9.81], True, 0.2, 0.02)
    body = RigidBody(100.0, np.eye(3) * 6.0, [0, 0, 1.2], [1, 0, 0, 0], twist0)
    delay = delay_model_from_params(period, 0.0)
    pc = PassivityController(period, 'standard')
    r_com = np.array([0, 0, -0.3])
    t0 = time.perf_counter()
    for _ in range(steps):
        _, q = plant.tcp_pose()
        R = rotation.to_matrix(q)
        wrench = ft.contact_wrench(plant.flange_wrench(), R, plant.tcp_twist(),
                                   plant.tcp_acceleration())
        body.step(wrench, period)
        v1 = body.twist_world()
        v2 = pc.step(wrench, v1, delay.push(v1)).command
        w = v2[3:]
        plant.step(np.concatenate((v2[:3] - np.cross(w, R @ r_com), w)))
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(prog='loop_ceiling')
    ap.add_argument('--steps', type=int, default=3000)
    a = ap.parse_args()
    print(f'{ceiling_steps_per_second(a.steps):.0f} steps/s')


if __name__ == '__main__':
    main()
