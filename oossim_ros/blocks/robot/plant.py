"""Robot plant interface used by the ``robot_plant`` node (pure, no ROS).

A plant is a position-controlled mechanism carrying the mock-up through an FT
sensor. Frames: world (z up); sensor frame S (FT sensor origin at the flange,
fixed to the mock-up). Twists are ``[v, ω]``: linear velocity of the sensor
origin and angular velocity, both in world axes. Wrenches are ``[f, τ]``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from oossim_ros.blocks import rotation


@dataclass(frozen=True)
class Payload:
    """Mock-up inertial parameters (sensor frame S)."""

    mass: float            # kg
    com: np.ndarray        # (3,) m, centre of mass in S
    inertia: np.ndarray    # (3, 3) kg·m², about the COM, S axes


class PlantOutputs(NamedTuple):
    """The plant's state at the end of a period, as floats: what the stepper publishes."""

    position: list[float]          # S in world, m
    quaternion: list[float]        # attitude of S, w x y z (w ≥ 0)
    rotation: list[float]          # R of S (S axes -> world), row-major 9
    twist: list[float]             # [v_S; ω], world axes
    acceleration: list[float]      # [a_S; α], world axes, gravity excluded
    flange_wrench: list[float]     # the mock-up's on the flange, S axes, about S
    contact_wrench: list[float]    # contacts on the mock-up, world axes, about its COM
    joint_positions: list[float]
    joint_velocities: list[float]


class Plant(ABC):
    """Robot carrying the mock-up; one ``step`` is one control period T."""

    joint_names: list[str]
    payload: Payload
    control_period: float      # T, s
    _k: int = 0                # control periods stepped (advance() counts them)

    @property
    def time(self) -> float:
        """Simulated time in s (step_count · T)."""
        return self._k * self.control_period

    @property
    def step_count(self) -> int:
        """Control periods stepped so far."""
        return self._k

    @abstractmethod
    def set_velocity(self, twist: np.ndarray) -> None:
        """Make the mock-up move at ``twist`` now (joint and setpoint velocities)."""

    latency_periods: int   # L: a command reaches the servos L advances after command()

    def step(self, cmd_twist: np.ndarray) -> None:
        """Advance T, servoing to the setpoint integrated from ``cmd_twist`` (held)."""
        self.command(cmd_twist)
        self.advance()

    @abstractmethod
    def command(self, cmd_twist: np.ndarray) -> None:
        """The controller takes the command of its next period (applied L advances later)."""

    @abstractmethod
    def advance(self) -> None:
        """Advance one period T on the oldest pending command (L + commands − advances of
        them are pending; RuntimeError if none)."""

    @abstractmethod
    def joint_positions(self) -> np.ndarray:
        """Joint positions (m or rad), order of ``joint_names``."""

    @abstractmethod
    def joint_velocities(self) -> np.ndarray:
        """Joint velocities (m/s or rad/s)."""

    @abstractmethod
    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Sensor frame in world: position (3,) m, quaternion (4,) w, x, y, z."""

    @abstractmethod
    def tcp_twist(self) -> np.ndarray:
        """(6,) world-axes twist of the sensor origin, m/s and rad/s."""

    @abstractmethod
    def tcp_acceleration(self) -> np.ndarray:
        """(6,) world-axes acceleration of the sensor origin (gravity excluded), at the
        instant of flange_wrench(): m/s² and rad/s²."""

    @abstractmethod
    def flange_wrench(self) -> np.ndarray:
        """(6,) wrench the mock-up exerts on the flange: S axes, torque about the S origin."""

    @abstractmethod
    def contact_wrench_world(self) -> np.ndarray:
        """(6,) total contact wrench on the mock-up: world axes, torque about its COM."""

    @abstractmethod
    def mockup_com_world(self) -> np.ndarray:
        """(3,) mock-up centre of mass in world, m."""

    def outputs(self) -> PlantOutputs:
        """All outputs of the present state at once (a plant may compute them faster)."""
        pos, quat = self.tcp_pose()
        return PlantOutputs(pos.tolist(), quat.tolist(),
                            rotation.to_matrix(quat).reshape(-1).tolist(),
                            self.tcp_twist().tolist(), self.tcp_acceleration().tolist(),
                            self.flange_wrench().tolist(), self.contact_wrench_world().tolist(),
                            self.joint_positions().tolist(), self.joint_velocities().tolist())


# --- shared by the plants --------------------------------------------------------------------
def as_vector(name: str, value: Any, n: int, bound: float = math.inf) -> np.ndarray:
    """``value`` as n finite floats within ±bound (ValueError naming ``name``)."""
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        v = np.full(1, math.nan)
    if v.size != n or not np.all(np.isfinite(v)) or np.any(np.abs(v) > bound):
        within = f' in [{-bound:g}, {bound:g}]' if math.isfinite(bound) else ''
        raise ValueError(f'{name}={value!r} must be {n} finite numbers{within}')
    return v


def twist_floats(name: str, value: Any) -> list[float]:
    """``as_twist`` as a list of floats, fast for a sequence of 6 finite floats."""
    try:
        v = [float(x) for x in value]
    except (TypeError, ValueError):
        v = []
    if len(v) != 6 or not math.isfinite(sum(v)):
        return as_twist(name, value).tolist()   # (raises, naming the argument)
    return v


def as_twist(name: str, value: Any) -> np.ndarray:
    """A twist or wrench argument: 6 finite numbers [v, ω] or [f, τ]."""
    return as_vector(name, value, 6)


def mockup_payload(mass: float, size: np.ndarray, com: np.ndarray,
                   inertia: Sequence[float] | None) -> Payload:
    """The mock-up's Payload (read-only arrays): ``inertia`` 9 values row-major about the COM,
    or None for a uniform box of edges ``size``."""
    if inertia is None:
        sx, sy, sz = size
        a = np.diag([sy * sy + sz * sz, sx * sx + sz * sz, sx * sx + sy * sy]) * mass / 12
    else:
        a = np.asarray(inertia, dtype=float).reshape(3, 3)
    com = np.array(com, dtype=float)
    com.flags.writeable = a.flags.writeable = False
    return Payload(mass, com, a)
