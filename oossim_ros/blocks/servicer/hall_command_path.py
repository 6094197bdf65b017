"""The hall's command path (``blocks.robot.command_path``): one clock, the two KR-120s'
commands and the arm's. Pure.

The command of step k = [client COM twist (6), servicer bus COM twist (6), arm command
(10: ``HallPlant.command_arm``)]: each twist passes its robot's safety limits (the contact
force: the interaction wrench on the client mock-up, ``HallPlant.client_contact_force``)
and is moved to its sensor frame (the client's lever: the mock-up COM; the servicer's: the
rendered bus COM ``bus_com``); a protective stop ramps both robots to rest and holds the
arm's last command. Sequential only (pipeline_depth 0): the arm's torques act in the
period right after the state they answer.
"""

from __future__ import annotations

import numpy as np

from oossim_ros.blocks import vec3
from oossim_ros.blocks.robot.safety import SafetyLimits
from oossim_ros.blocks.servicer.hall_plant import HallPlant
from oossim_ros.blocks.twist_transport import com_to_sensor
from oossim_ros.wire import topics as t
from oossim_ros.wire.topics import SERVICER

COMMAND_SIZE = 22
TWISTS = (slice(0, 6), slice(6, 12))
ARM = slice(12, 22)


class HallCommandPath:
    size = COMMAND_SIZE

    def __init__(self, plant: HallPlant, limits: SafetyLimits, bus_com):
        self.plant, self.limits = plant, limits
        self._coms = (plant.client.payload.com.tolist(), np.asarray(bus_com, float).tolist())
        self._outs = None

    def snapshot(self):
        outs = self._outs = [r.outputs() for r in self.plant.robots]
        levers = [vec3.mat_vec(o.rotation, c) for o, c in zip(outs, self._coms)]
        return levers, self.plant.client_contact_force()

    def violation(self, cmd, held, dt, snapshot) -> str | None:
        for name, part in zip(('client', SERVICER), TWISTS):
            cause = self.limits.violation(cmd[part], held[part], dt, snapshot[1])
            if cause is not None:
                return f'{name}: {cause}'
        return None

    def ramp(self, held, period) -> list[float]:
        return [*(x for p in TWISTS for x in self.limits.ramp_to_rest(held[p], period)),
                *held[ARM]]

    def deliver(self, cmd, snapshot) -> None:
        for robot, part, lever in zip(self.plant.robots, TWISTS, snapshot[0]):
            robot.command(com_to_sensor(cmd[part], lever))
        self.plant.command_arm(cmd[ARM])

    def outputs(self, age, push) -> dict:
        """Both robots' outputs (the servicer's under ``servicer/``) and the arm's state."""
        out = {}
        for o, ns in zip(self._outs, ('', SERVICER)):
            def name(topic, ns=ns):
                return t.within(ns, topic) if ns else topic
            w, x, y, z = o.quaternion
            out.update({
                name(t.TCP_POSE): [*o.position, x, y, z, w], name(t.TCP_TWIST): o.twist,
                name(t.TCP_ACCEL): o.acceleration, name(t.FT_RAW): o.flange_wrench,
                name(t.PLANT_RECORD): [*(push if not ns else [0.0] * 6), *o.joint_positions,
                                       *o.joint_velocities, age]})
            if ns:
                out[name(t.ARM_STATE)] = self.plant.arm_state()
        return out
