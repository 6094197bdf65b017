"""The command's path into a plant: what the stepper needs of a plant at each state (the
snapshot a command is applied with, the safety check, the ramp of a protective stop, the
hand-over to the plant's controller, the state's outputs). Pure.

``RobotCommandPath`` serves the one-robot plants (arm, carrier); the hall has its own
(``blocks.servicer.hall_command_path``).
"""

from __future__ import annotations

from typing import Any, Protocol, Sequence

from oossim_ros.blocks import vec3
from oossim_ros.blocks.robot.plant import Plant, PlantOutputs
from oossim_ros.blocks.robot.safety import SafetyLimits
from oossim_ros.blocks.twist_transport import com_to_sensor
from oossim_ros.wire import topics as t


class CommandPath(Protocol):
    """What ``runner.plant_stepper.PlantStepper`` asks of its plant."""

    size: int          # values in one step's command

    def snapshot(self) -> Any:
        """The plant just reached a new state: what applying its command needs later."""

    def violation(self, cmd: Sequence[float], held: Sequence[float], dt: float,
                  snapshot: Any) -> str | None:
        """The first safety limit ``cmd`` (after ``held``, ``dt`` later) crosses, or None."""

    def ramp(self, held: Sequence[float], period: float) -> list[float]:
        """The next command of a protective stop."""

    def deliver(self, cmd: Sequence[float], snapshot: Any) -> None:
        """Hand the step's command to the plant's controller."""

    def outputs(self, age: float, push: Sequence[float]) -> dict[t.Topic, Sequence[float]]:
        """The current state's outputs by topic (``age``: the applied command's age, s)."""


class RobotCommandPath:
    """One robot carrying the mock-up: the command is its COM twist (world), moved to the
    sensor frame with the state's lever R·c (c: the mock-up COM in S)."""

    size = 6

    def __init__(self, plant: Plant, limits: SafetyLimits):
        self.plant, self.limits = plant, limits
        self._com = plant.payload.com.tolist()
        self.out: PlantOutputs | None = None

    def snapshot(self) -> tuple[tuple[float, float, float], list[float]]:
        o = self.out = self.plant.outputs()
        return vec3.mat_vec(o.rotation, self._com), o.contact_wrench

    def violation(self, cmd, held, dt, snapshot) -> str | None:
        return self.limits.violation(cmd, held, dt, snapshot[1])

    def ramp(self, held, period) -> list[float]:
        return self.limits.ramp_to_rest(held, period).tolist()

    def deliver(self, cmd, snapshot) -> None:
        self.plant.command(com_to_sensor(cmd, snapshot[0]))

    def outputs(self, age, push) -> dict[t.Topic, Sequence[float]]:
        o = self.out
        w, x, y, z = o.quaternion
        return {t.TCP_POSE: [*o.position, x, y, z, w], t.TCP_TWIST: o.twist,
                t.TCP_ACCEL: o.acceleration, t.FT_RAW: o.flange_wrench,
                t.PLANT_RECORD: [*(c + p for c, p in zip(o.contact_wrench, push)),
                                 *o.joint_positions, *o.joint_velocities, age]}
