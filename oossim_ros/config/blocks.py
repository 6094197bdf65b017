"""The blocks' typed configs: frozen dataclasses of the Spec lists in ``schema``. Pure (no ROS).

A config's fields are its block's Specs (same names, same order; checked at import), their
defaults the Specs' defaults. Every construction (``from_values``, the constructor,
``dataclasses.replace``) validates each value through its Spec and then the constraints
between the values (``check``), raising ParameterError naming the parameter; the blocks
take a config and do not check it again. ``from_node`` maps a node's validated parameters
to the config of the block it builds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from oossim_ros.config.schema import (ARM_PLANT, BILATERAL_TDPA, CARRIER_PLANT, DELAY_MODEL,
                                      DELAY_PATH, FT_COMPENSATION, FT_SENSOR_MODEL,
                                      HAPTIC_DEVICE, OPERATOR, PASSIVITY, SPACE_LINK,
                                      TOOL_SLAVE, ParameterError, Spec)

MAX_CUTOFF_TIMES_PERIOD = 0.45
"""cutoff_hz · T allowed at most (Nyquist is 0.5)."""

Vector = tuple[float, ...]


def _plain(value: Any) -> Any:
    """numpy values as the Python values a Spec validates."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value.item() if isinstance(value, np.generic) else value


def _fail(name: str, value: Any, why: str) -> ParameterError:
    return ParameterError(f"parameter '{name}' = {value!r} {why}")


class BlockConfig:
    """Base of the configs (see the module docstring)."""

    SPECS: ClassVar[tuple[Spec, ...]] = ()

    def __post_init__(self) -> None:
        for s in self.SPECS:
            value = s.validate(_plain(getattr(self, s.name)))
            object.__setattr__(self, s.name, tuple(value) if isinstance(value, list) else value)
        self.check()

    def check(self) -> None:
        """Constraints between the parameters (ParameterError naming one of them)."""

    @classmethod
    def from_values(cls, values: Mapping[str, Any] | None = None, **more: Any):
        """The config of ``values`` (and ``more``), the Specs' defaults for the rest."""
        values = {**(values or {}), **more}
        names = [s.name for s in cls.SPECS]
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise ParameterError(f"unknown parameter '{unknown[0]}'; {cls.__name__} has: "
                                 f"{', '.join(names)}")
        return cls(**values)

    def values(self) -> dict[str, Any]:
        return {s.name: getattr(self, s.name) for s in self.SPECS}

    @classmethod
    def from_node(cls, p: Mapping[str, Any]):
        """The config of a node's validated parameters that have the config's names (a
        config whose node names them otherwise overrides this)."""
        return cls.from_values({s.name: p[s.name] for s in cls.SPECS})


def _config_of(specs: list[Spec]):
    """Make the class a frozen dataclass of ``specs``: its annotated fields must be their
    names in order; the defaults are theirs."""
    def make(cls):
        names = list(cls.__dict__.get('__annotations__', {}))
        if names != [s.name for s in specs]:
            raise TypeError(f'{cls.__name__} fields {names} are not its Specs '
                            f'{[s.name for s in specs]}')
        for s in specs:
            setattr(cls, s.name, tuple(s.default) if isinstance(s.default, list) else s.default)
        cls = dataclasses.dataclass(frozen=True)(cls)
        cls.SPECS = tuple(specs)
        return cls
    return make


def _check_quaternion(name: str, quat: Vector) -> None:
    if np.linalg.norm(quat) < 1e-9:
        raise _fail(name, quat, 'is not a non-zero quaternion w, x, y, z')


def _check_inertia(name: str, inertia: Vector | None) -> None:
    """Symmetric positive definite and physically realisable (triangle inequality)."""
    if inertia is None:
        return
    a = np.asarray(inertia, float).reshape(3, 3)
    ok = bool(np.allclose(a, a.T, rtol=1e-9, atol=1e-12 * max(1.0, np.abs(a).max())))
    if ok:
        ev = np.linalg.eigvalsh(a)
        ok = ev[0] > 0 and ev[0] + ev[1] >= ev[2] * (1 - 1e-9)
    if not ok:
        raise _fail(name, inertia, 'is not a symmetric positive definite inertia (kg*m^2) '
                    'whose principal moments satisfy the triangle inequality')


_PLANT_FROM_NODE = ('control_period', 'substeps', 'mockup_mass', 'mockup_size', 'mockup_com',
                    'mockup_inertia', 'contact_enabled', 'contact_position', 'contact_stiffness',
                    'contact_damping', 'initial_position', 'initial_orientation')


@_config_of(ARM_PLANT)
class ArmConfig(BlockConfig):
    """ArmPlant's parameters (schema.ARM_PLANT)."""

    backend: str
    control_period: float
    substeps: int
    mockup_mass: float
    mockup_size: Vector
    mockup_com: Vector
    mockup_inertia: Vector | None
    contact_enabled: bool
    contact_position: float
    contact_stiffness: float
    contact_damping: float
    initial_position: Vector
    initial_orientation: Vector
    initial_joints: Vector
    latency_periods: int
    servo_bandwidth: float
    servo_damping: float
    servo_kp: Vector | None
    servo_kd: Vector | None
    gravity_feedforward: bool
    friction_feedforward: bool
    joint_lower: Vector | None
    joint_upper: Vector | None
    joint_velocity_limit: Vector | None
    workspace_min: Vector
    workspace_max: Vector
    joint_margin: float
    velocity_scale: float
    ik_damping: float
    ik_manipulability_threshold: float

    def check(self) -> None:
        _check_inertia('mockup_inertia', self.mockup_inertia)
        _check_quaternion('initial_orientation', self.initial_orientation)
        lo, hi = np.asarray(self.workspace_min), np.asarray(self.workspace_max)
        if np.any(lo >= hi):
            raise ParameterError(f"parameters 'workspace_min' = {self.workspace_min!r} / "
                                 f"'workspace_max' = {self.workspace_max!r}: need min < max on "
                                 'every axis')
        pos = np.asarray(self.initial_position)
        if np.any(pos < lo) or np.any(pos > hi):
            raise _fail('initial_position', self.initial_position,
                        'is outside the workspace box workspace_min..workspace_max')

    @classmethod
    def from_node(cls, p: Mapping[str, Any]) -> ArmConfig:
        """The arm of robot_plant's parameters."""
        return cls.from_values({k: p[k] for k in _PLANT_FROM_NODE},
                               backend=p['plant_backend'], latency_periods=p['arm_latency_periods'],
                               servo_bandwidth=p['arm_servo_bandwidth'])


@_config_of(CARRIER_PLANT)
class CarrierConfig(BlockConfig):
    """CarrierPlant's parameters (schema.CARRIER_PLANT)."""

    control_period: float
    substeps: int
    mockup_mass: float
    mockup_size: Vector
    mockup_com: Vector
    mockup_inertia: Vector | None
    contact_enabled: bool
    contact_position: float
    contact_stiffness: float
    contact_damping: float
    servo_kp_lin: float
    servo_kd_lin: float
    servo_kp_rot: float
    servo_kd_rot: float
    initial_position: Vector
    initial_orientation: Vector
    latency_periods: int

    def check(self) -> None:
        _check_inertia('mockup_inertia', self.mockup_inertia)
        _check_quaternion('initial_orientation', self.initial_orientation)

    @classmethod
    def from_node(cls, p: Mapping[str, Any]) -> CarrierConfig:
        """The carrier of robot_plant's parameters."""
        return cls.from_values({k: p[k] for k in _PLANT_FROM_NODE},
                               **{k: p[k] for k in ('servo_kp_lin', 'servo_kd_lin',
                                                    'servo_kp_rot', 'servo_kd_rot')},
                               latency_periods=p['carrier_latency_periods'])


@_config_of(FT_SENSOR_MODEL)
class FtSensorConfig(BlockConfig):
    """FtSensorModel's parameters (schema.FT_SENSOR_MODEL)."""

    control_period: float
    bias: Vector
    noise_force_std: float
    noise_torque_std: float
    cutoff_hz: float
    range_force: Vector
    range_torque: Vector
    resolution_force: Vector
    resolution_torque: Vector
    output_decimation: int
    seed: int

    def check(self) -> None:
        fc_max = MAX_CUTOFF_TIMES_PERIOD / self.control_period
        if self.cutoff_hz > fc_max:
            raise _fail('cutoff_hz', self.cutoff_hz, f'is above 0.45/control_period; allowed: '
                        f'0 (off) or in (0, {fc_max:g}] Hz')

    @classmethod
    def from_node(cls, p: Mapping[str, Any]) -> FtSensorConfig:
        """ft_sensor's sensor model (its noise and seed stay off: FtCompensation adds the
        noise)."""
        return cls.from_values(
            control_period=p['control_period'], bias=p['bias'], cutoff_hz=p['filter_cutoff'],
            **{k: [p[k]] * 3 for k in ('range_force', 'range_torque', 'resolution_force',
                                       'resolution_torque')},
            output_decimation=p['output_decimation'])


@_config_of(FT_COMPENSATION)
class FtCompensationConfig(BlockConfig):
    """FtCompensation's parameters (schema.FT_COMPENSATION): the known payload, gravity and
    the measurement noise the emulator adds."""

    payload_mass: float
    payload_com: Vector
    payload_inertia: Vector
    gravity: Vector
    compensate_inertia: bool
    noise_force_std: float
    noise_torque_std: float
    seed: int


@_config_of(PASSIVITY)
class PassivityConfig(BlockConfig):
    """PassivityController's parameters (schema.PASSIVITY)."""

    control_period: float
    pc_mode: str
    beta_max: float
    force_epsilon: float
    observer: str
    plant_lag_periods: int
    correction_rate: float
    channel_force_min: float
    correction_angular_rate: float


@_config_of(DELAY_MODEL)
class DelayConfig(BlockConfig):
    """DelayModel's parameters (schema.DELAY_MODEL), physical units."""

    control_period: float
    delay_ms: float
    variation_ms: float
    variation_kind: str
    variation_period: float
    jitter_ms: float
    loss_probability: float
    loss_burst_length: float
    initial_fill: str
    jitter_kind: str
    seed: int

    def check(self) -> None:
        if self.variation_ms > self.delay_ms:
            raise _fail('variation_ms', self.variation_ms,
                        f'is above delay_ms; allowed: in [0, delay_ms={self.delay_ms!r}] ms')
        if self.variation_kind == 'none' and self.variation_ms > 0:
            raise _fail('variation_kind', self.variation_kind,
                        "with variation_ms > 0; allowed: 'sine' or 'random'")
        if self.variation_period < 2 * self.control_period:
            raise _fail('variation_period', self.variation_period, 'is below 2 control periods; '
                        f'allowed: >= {2 * self.control_period:g} s')
        p, L = self.loss_probability, self.loss_burst_length
        if 0 < L < 1:
            raise _fail('loss_burst_length', L,
                        'is in (0, 1); allowed: 0 (independent losses) or >= 1 (mean burst)')
        if L and p > L / (L + 1):
            raise _fail('loss_probability', p, f'is above L/(L+1) = {L / (L + 1):.4g} for '
                        f'loss_burst_length L = {L!r}')

    @classmethod
    def from_node(cls, p: Mapping[str, Any], prefix: str, seed: int) -> DelayConfig:
        """One path of delay_channel's parameters (``prefix`` '' for the command path,
        'measurement_' for the measurement path)."""
        return cls.from_values({s.name: p[prefix + s.name] for s in DELAY_PATH},
                               control_period=p['control_period'], seed=seed)


# --- telepresence ------------------------------------------------------------------------------
@_config_of(OPERATOR)
class OperatorConfig(BlockConfig):
    """The operator's parameters (schema.OPERATOR; blocks.telepresence.operator)."""

    control_period: float
    model: str
    co_contraction: float
    target: Vector
    reach_duration: float
    reflex_delay: float
    reflex_gain: float
    reflex_velocity: float
    fiber_length: float
    fiber_damping: float
    posture: Vector
    grip_stiffness: float
    grip_damping: float
    msd_mass: float
    msd_damping: float
    msd_stiffness: float

    def check(self) -> None:
        if not 0.05 < self.posture[1] < 3.0:
            raise _fail('posture', self.posture, 'has an elbow angle outside (0.05, 3.0) rad: '
                        'a straight or folded elbow has no unique hand-to-joint map')


@_config_of(HAPTIC_DEVICE)
class HapticDeviceConfig(BlockConfig):
    """The haptic device's parameters (schema.HAPTIC_DEVICE)."""

    control_period: float
    device_mass: float
    device_damping: float
    workspace_radius: float
    workspace_height: float
    wall_stiffness: float
    wall_damping: float
    force_limit: float
    initial_position: Vector

    def check(self) -> None:
        need = 0.5 * self.wall_stiffness * self.control_period
        if self.wall_damping < need:
            raise _fail('wall_damping', self.wall_damping, f'is below wall_stiffness*T/2 = '
                        f'{need:g} N*s/m: the sampled wall would not be passive')


@_config_of(BILATERAL_TDPA)
class BilateralTdpaConfig(BlockConfig):
    """Both ends of the bilateral channel (schema.BILATERAL_TDPA)."""

    control_period: float
    pc_mode: str
    force_limit: float
    master_observer: str
    drift_compensation: bool
    drift_gain: float
    drift_speed_max: float
    drift_contact_force: float
    beta_max: float
    force_epsilon: float


@_config_of(SPACE_LINK)
class SpaceLinkConfig(DelayConfig):
    """One direction of the space link: DelayConfig with a geostationary hop's defaults
    (schema.SPACE_LINK)."""

    control_period: float
    delay_ms: float
    variation_ms: float
    variation_kind: str
    variation_period: float
    jitter_ms: float
    loss_probability: float
    loss_burst_length: float
    initial_fill: str
    jitter_kind: str
    seed: int


@_config_of(TOOL_SLAVE)
class ToolConfig(BlockConfig):
    """The slave's tool point and its environment (schema.TOOL_SLAVE)."""

    control_period: float
    lag: float
    initial_position: Vector
    environment: str
    wall_position: float
    wall_stiffness: float
    wall_damping: float

    def check(self) -> None:
        need = 0.5 * self.wall_stiffness * self.control_period
        if self.wall_damping < need:
            raise _fail('wall_damping', self.wall_damping, f'is below wall_stiffness*T/2 = '
                        f'{need:g} N*s/m: the sampled wall would not be passive')
