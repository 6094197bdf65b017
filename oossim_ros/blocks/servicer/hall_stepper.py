"""The stepper of the hall plant: one clock, the two KR-120s' commands and the arm's.

Pure (no ROS). ``PlantStepper``'s lockstep / realtime stepping, re-sends, watchdog and
protective stop, with the command of step k = [client COM twist (6), servicer bus COM
twist (6), arm command (10: ``HallPlant.command_arm``)]: each twist passes its robot's
safety limits and is moved to its sensor frame (the client's lever: the mock-up COM; the
servicer's: the rendered bus COM ``bus_com``); a protective stop ramps both robots to
rest and holds the arm's last command. Sequential only (pipeline_depth 0): the arm's
torques act in the period right after the state they answer.
"""

from __future__ import annotations

import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.stepper import PlantStepper
from oossim_ros.blocks.servicer.hall_plant import HallPlant
from oossim_ros.blocks.twist_transport import com_to_sensor
from oossim_ros.wire import topics as t

SERVICER = 'servicer'
COMMAND_SIZE = 22
TWISTS = (slice(0, 6), slice(6, 12))
ARM = slice(12, 22)


class HallStepper(PlantStepper):
    def __init__(self, plant: HallPlant, pushes, limits, config, sink, initial_command,
                 bus_com):
        if config.pipeline_depth != 0:
            raise ValueError("parameter 'robot_plant.pipeline_depth' must be 0 with plant "
                             f"'hall' (got {config.pipeline_depth}): the arm's torques answer "
                             'the state of the step before')
        initial = np.asarray(initial_command, float)
        if initial.shape != (COMMAND_SIZE,):
            raise ValueError(f'the hall\'s command has {COMMAND_SIZE} values')
        self.bus_com = np.asarray(bus_com, float)
        self._coms = (plant.client.payload.com, self.bus_com)
        super().__init__(plant, pushes, limits, config, sink, initial_command=initial)

    def _snapshot(self) -> None:
        poses = [r.tcp_pose() for r in self.plant.robots]
        levers = [rotation.to_matrix(q) @ c for (_, q), c in zip(poses, self._coms)]
        self.pose, self.poses = poses[0], poses
        self._snapshots[self.k] = (levers, self.contact)

    def _violation(self, cmd, dt, snapshot):
        for name, part in zip(('client', SERVICER), TWISTS):
            cause = self.limits.violation(cmd[part], self.held[part], dt, snapshot[1])
            if cause is not None:
                return f'{name}: {cause}'
        return None

    def _ramp(self) -> np.ndarray:
        T = self.cfg.period
        return np.concatenate([*(self.limits.ramp_to_rest(self.held[p], T) for p in TWISTS),
                               self.held[ARM]])

    def _command(self, cmd, snapshot) -> None:
        for robot, part, lever in zip(self.plant.robots, TWISTS, snapshot[0]):
            robot.command(com_to_sensor(cmd[part], lever))
        self.plant.command_arm(cmd[ARM])

    def state_outputs(self, k: int) -> dict:
        """Both robots' outputs (the servicer's under ``servicer/``) and the arm's state."""
        out = {}
        age = (k - self.command_step(k)) * self.cfg.period
        for robot, (pos, quat), ns in zip(self.plant.robots, self.poses, ('', SERVICER)):
            def name(topic, ns=ns):
                return t.within(ns, topic) if ns else topic
            push = self.push if not ns else np.zeros(6)
            out.update({
                name(t.TCP_POSE): t.pose_fields(pos, quat), name(t.TCP_TWIST): robot.tcp_twist(),
                name(t.TCP_ACCEL): robot.tcp_acceleration(),
                name(t.FT_RAW): robot.flange_wrench(),
                name(t.PLANT_RECORD): [*push.tolist(), *robot.joint_positions().tolist(),
                                       *robot.joint_velocities().tolist(), age]})
            if ns:
                out[name(t.ARM_STATE)] = self.plant.arm_state()
        return out
