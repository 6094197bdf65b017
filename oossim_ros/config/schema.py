"""Every node's and every block's parameters: name, default, description, allowed range.
Pure (no ROS).

The nodes declare ``NODE_PARAMETERS`` through rclpy; ``scripts/run_sim.sh`` validates
overrides against the same table before anything starts. ``BLOCK_PARAMETERS`` are what
the blocks (plants, FT sensor model, delay model) take, as typed configs
(``config.blocks``); a quantity that is both a node and a block parameter has one Spec
(the same object, or one derived from it: renamed, another default, per axis).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any


DOUBLE, INT, BOOL, STRING = 'double', 'int', 'bool', 'string'
DOUBLE_ARRAY = 'double_array'


class ParameterError(ValueError):
    """A parameter value outside its allowed range (message names the parameter)."""


# YAML 1.1 reads these words as booleans: PyYAML (scenario files, run_sim --set), rcl's
# parameter files and the ros2 CLI (`ros2 param set /tdpa pc_mode off` sends false). A
# string parameter with one of them among its choices takes the boolean back as that word.
YAML_BOOLEAN_WORDS = {False: ('off', 'no', 'false'), True: ('on', 'yes', 'true')}


@dataclass(frozen=True)
class Spec:
    name: str
    type: str
    default: Any
    description: str
    min: float | None = None
    max: float | None = None
    choices: tuple = ()
    length: int | None = None      # exact length of an array parameter
    unit: str = ''
    live: bool = False             # may change during a run (ros2 param set), at a step
    optional: bool = False         # None allowed (the block then derives the value)

    def allowed(self) -> str:
        if self.choices:
            return 'one of ' + ' | '.join(map(str, self.choices))
        parts = []
        if self.type == DOUBLE_ARRAY:
            parts.append(f'{self.length} values' if self.length else 'a list')
        if self.min is not None or self.max is not None:
            fmt = (lambda v: str(int(v))) if self.type == INT else (lambda v: f'{v:g}')
            lo = '-inf' if self.min is None else fmt(self.min)
            hi = 'inf' if self.max is None else fmt(self.max)
            parts.append(f'in [{lo}, {hi}]' + (f' {self.unit}' if self.unit else ''))
        text = ', '.join(parts) or self.type
        return 'None or ' + text if self.optional else text

    def as_typed(self, value: Any) -> Any:
        """``value`` as it was meant, in the spec's type where that is unambiguous (never
        raises; ``validate`` judges the result): an integer for a double (``-p
        duration:=30``), integers in a double array, and a YAML boolean for a string
        parameter whose choices hold its word (``pc_mode: off`` read as false)."""
        def num(v):
            return float(v) if isinstance(v, int) and not isinstance(v, bool) else v
        if self.type == DOUBLE:
            return num(value)
        if self.type == DOUBLE_ARRAY and isinstance(value, (list, tuple)):
            return [num(v) for v in value]
        if self.type == STRING and isinstance(value, bool):
            return next((w for w in YAML_BOOLEAN_WORDS[value] if w in self.choices), value)
        return value

    def validate(self, value: Any, node: str = '') -> Any:
        """Return the value coerced to the spec's type or raise ParameterError (a YAML
        boolean that spells one of a string parameter's choices is that choice)."""
        where = f'{node}.{self.name}' if node else self.name

        def fail(why: str) -> ParameterError:
            return ParameterError(f"parameter '{where}' = {value!r} {why}; allowed: {self.allowed()}")

        def number(v: Any, integer: bool) -> float | int:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise fail('is not a number')
            if integer and (not float(v).is_integer()):
                raise fail('is not an integer')
            if not math.isfinite(v):
                raise fail('is not finite')
            if (self.min is not None and v < self.min) or (self.max is not None and v > self.max):
                raise fail('is out of range')
            return int(v) if integer else float(v)

        if value is None and self.optional:
            return None
        if self.type == DOUBLE:
            return number(value, False)
        if self.type == INT:
            return number(value, True)
        if self.type == BOOL:
            if not isinstance(value, bool):
                raise fail('is not true/false')
            return value
        if self.type == STRING:
            value = self.as_typed(value)
            if not isinstance(value, str):
                raise fail('is not a string')
            if self.choices and value not in self.choices:
                raise fail('is not allowed')
            return value
        if not isinstance(value, (list, tuple)):
            raise fail('is not a list')
        if self.length is not None and len(value) != self.length:
            raise fail(f'has {len(value)} values')
        return [number(v, False) for v in value]


def _d(name, default, description, lo=None, hi=None, unit=''):
    return Spec(name, DOUBLE, float(default), description, lo, hi, unit=unit)


def _i(name, default, description, lo=None, hi=None):
    return Spec(name, INT, int(default), description, lo, hi)


def _v(name, default, description, lo=None, hi=None, unit=''):
    return Spec(name, DOUBLE_ARRAY, [float(x) for x in default], description, lo, hi,
                length=len(default), unit=unit)


def _s(name, default, description, choices=()):
    return Spec(name, STRING, default, description, choices=tuple(choices))


def _b(name, default, description):
    return Spec(name, BOOL, bool(default), description)


def live(spec: Spec) -> Spec:
    """The parameter may be set during a run; it takes effect at a step boundary."""
    return dataclasses.replace(spec, live=True)


# One delay path (delay_line.DelayModel); delay_channel has two, its parameters derived
# from these (prefixed, described as the path).
DELAY_PATH = [
    _d('delay_ms', 0.0, 'mean delay; mu = round(delay/T) samples (a change is reached one '
       'sample per step)', 0, 5000, 'ms'),
    _d('variation_ms', 0.0, 'amplitude of the time-varying delay (<= delay_ms)', 0, 5000, 'ms'),
    _s('variation_kind', 'none', 'how the delay varies', ['none', 'sine', 'random']),
    _d('variation_period', 1.0, 'period of the variation', 1e-3, 1e5, 's'),
    _d('jitter_ms', 0.0, 'per-message random extra delay, up to', 0, 5000, 'ms'),
    _d('loss_probability', 0.0, 'probability a message is lost (the receiver holds the last '
       'one)', 0, 0.99),
    _d('loss_burst_length', 0.0, 'mean burst of losses (0: independent)', 0, 1e4, 'messages'),
    _s('initial_fill', 'first', 'output before the first arrival: the first input or zeros',
       ['first', 'zero']),
]
DELAY_LIVE = ('delay_ms', 'variation_ms', 'jitter_ms', 'loss_probability', 'loss_burst_length')


def _delay_path(prefix: str, what: str) -> list[Spec]:
    """delay_channel's parameters of one path; the command path's delay, variation, jitter
    and loss are live."""
    return [dataclasses.replace(s, name=prefix + s.name, description=f'{what}: {s.description}',
                                live=not prefix and s.name in DELAY_LIVE) for s in DELAY_PATH]


CONTROL_PERIOD = _d('control_period', 0.001, 'sample time T of the loop', 1e-4, 0.1, 's')
SEED = _i('seed', 0, 'seed of the random generators (noise, delay models)', 0, 2**31 - 1)
GRAVITY = _v('gravity', [0.0, 0.0, -9.81], 'gravity vector in the world frame', -20, 20, 'm/s^2')
TIMING = _s('timing', 'lockstep', 'lockstep: the plant steps when the command of the step is in '
            '(sim time, deterministic); realtime: on the wall clock, the command of step j - A '
            'at step j (playout_periods)', ['lockstep', 'realtime'])
# Graph-wide: one value for the whole graph (the scenario's '/**' section, --rate, --seed,
# --timing), declared by every node; a node whose value differs from another's is refused.
SERVICER_GRAPH = _b('servicer', False, "the capture's graph: the servicer side (its chain under the "
              "namespace servicer/, servicer_arm) runs too, the plant is the hall")
PLAYOUT = _i('playout_periods', 2, 'realtime: the playout point A: at step j the plant applies '
             'the command stamped j - A (the newest before it if that has not come) and the '
             'delay channel takes A off the configured delay, so the loop delay is exact '
             'while the transport lag is below A*T', 0, 1000)
GRAPH = [CONTROL_PERIOD, SEED, TIMING, SERVICER_GRAPH, PLAYOUT]
GRAPH_NAMES = frozenset(s.name for s in GRAPH)
INPUT_DEPTH = _i('input_depth', 0, 'history depth of the loop inputs; 0: by the timing, 100 in '
                 'lockstep (every step kept) and 1 in realtime (only the newest: no backlog, '
                 'late steps are skipped)', 0, 10000)
DIAG_PERIOD = _d('diagnostics_period', 1.0, 'period of the diagnostics message (message time)',
                 0.01, 60, 's')

# ft_sensor parameters of its sensor model (FT_SENSOR_MODEL)
BIAS = live(_v('bias', [0.0] * 6, 'sensor bias added to the raw wrench (removed by ~/tare)',
               -1e4, 1e4))
NOISE_FORCE_STD = live(_d('noise_force_std', 0.2, 'standard deviation of the Gaussian force '
                          'noise', 0, 1e3, 'N'))
NOISE_TORQUE_STD = live(_d('noise_torque_std', 0.02, 'standard deviation of the Gaussian torque '
                           'noise', 0, 1e3, 'N*m'))
FILTER_CUTOFF = _d('filter_cutoff', 0.0, "cut-off of the sensor's 2nd-order Butterworth low-pass "
                   '(0: off; at most 0.45/T)', 0, 1e5, 'Hz')
RANGE_FORCE = _d('range_force', 2500.0, 'measuring range per force axis (saturation beyond)',
                 1e-3, 1e7, 'N')
RANGE_TORQUE = _d('range_torque', 400.0, 'measuring range per torque axis', 1e-3, 1e7, 'N*m')
RESOLUTION_FORCE = _d('resolution_force', 0.0, 'quantisation step of the force (0: off)', 0, 1e3,
                      'N')
RESOLUTION_TORQUE = _d('resolution_torque', 0.0, 'quantisation step of the torque (0: off)', 0,
                       1e3, 'N*m')
OUTPUT_DECIMATION = _i('output_decimation', 1, 'a new sensor sample every d control periods '
                       '(held between)', 1, 1000)

# robot_plant parameters of its plant (ARM_PLANT, CARRIER_PLANT)
PLANT_BACKEND = _s('plant_backend', 'mujoco', 'physics of the arm: mujoco (full contact) or '
                   'pinocchio (ABA + compliant contact)', ['mujoco', 'pinocchio'])
ARM_LATENCY = _i('arm_latency_periods', 3, "arm: the robot controller's interpolation latency",
                 0, 100)
ARM_SERVO_BANDWIDTH = _d('arm_servo_bandwidth', 10.0, 'arm: joint position-loop bandwidth', 0.1,
                         200, 'Hz')
CARRIER_LATENCY = _i('carrier_latency_periods', 0, "carrier: the controller's command latency "
                     '(0: the near-ideal carrier of the known-answer tests)', 0, 100)
SUBSTEPS = _i('substeps', 2, 'physics steps per control period', 1, 100)
MOCKUP_MASS = _d('mockup_mass', 100.0, 'mock-up mass', 1e-3, 1e4, 'kg')
MOCKUP_INERTIA = _v('mockup_inertia', [6.0, 0, 0, 0, 6.0, 0, 0, 0, 6.0],
                    'mock-up inertia about its centre of mass, sensor frame, row-major 3x3',
                    -1e5, 1e5, 'kg*m^2')
MOCKUP_COM = _v('mockup_com', [0.0, 0.0, -0.3], 'mock-up centre of mass in the sensor frame',
                -5, 5, 'm')
MOCKUP_SIZE = _v('mockup_size', [0.6, 0.6, 0.6], 'mock-up box edge lengths', 0.01, 10, 'm')
PLANT_INITIAL_POSITION = _v('initial_position', [1.35, 0.0, 1.5], 'initial FT sensor origin '
                            '(world)', -100, 100, 'm')
PLANT_INITIAL_ORIENTATION = _v('initial_orientation', [1.0, 0.0, 0.0, 0.0],
                               'initial sensor attitude quaternion w, x, y, z', -1, 1)
# plant 'hall': the servicer's KR-120 (its own base frame, hall.SERVICER_BASE) and the LWR
HALL_SERVICER = (
    _v('servicer_initial_position', [1.35, 0.0, 1.5], "hall: the servicer's initial FT sensor "
       'origin (its base frame)', -100, 100, 'm'),
    _v('servicer_initial_orientation', [1.0, 0.0, 0.0, 0.0], "hall: the servicer's initial "
       'sensor attitude quaternion w, x, y, z (its base frame)', -1, 1),
    _v('servicer_initial_twist', [0.0] * 6, "hall: the servicer bus COM's initial twist (its "
       'base frame)', -100, 100),
    _v('servicer_bus_com', [0.0, 0.0, 0.6], "hall: the rendered servicer bus's centre of mass "
       'in its sensor frame (the lever of its commands)', -5, 5, 'm'),
    _v('arm_initial_joints', [0.0, 0.7, 0.0, 1.7, 0.0, 1.0, 0.0, 0.04, 0.04], "hall: the LWR's "
       'initial joints A1..A7 (rad) and finger half-openings (m)', -10, 10),
    # the LWR's own joint controller (at 1 kHz, on servicer_arm's targets)
    _v('arm_joint_stiffness', [1000.0, 1000.0, 600.0, 600.0, 200.0, 100.0, 50.0],
       "hall: the LWR's joint impedance stiffness K, A1..A7", 0.0, 1e5, 'N*m/rad'),
    _d('arm_joint_damping_ratio', 0.7, "hall: the LWR's joint impedance damping ratio of every "
       'mode of (M(q), K)', 0.0, 10.0),
    _v('arm_relative_damping', [200.0, 20.0], "hall: after the grasp, the LWR's damping of the "
       'relative twist of client and bus, linear (N*s/m) and angular (N*m*s/rad)', 0.0, 1e5),
)
CONTACT_ENABLED = _b('contact_enabled', True, 'place the contact object (a wall facing -x)')
CONTACT_POSITION = _d('contact_position', 1.665, 'x of the contact object face (world)', -100,
                      100, 'm')
CONTACT_STIFFNESS = live(_d('contact_stiffness', 2e4, 'contact stiffness', 1.0, 1e8, 'N/m'))
CONTACT_DAMPING = live(_d('contact_damping', 50.0, 'contact damping', 0.0, 1e6, 'N*s/m'))
SERVO_KP_LIN = _d('servo_kp_lin', 3e6, 'translational servo stiffness', 1.0, 1e10, 'N/m')
SERVO_KD_LIN = _d('servo_kd_lin', 4e4, 'translational servo damping', 0.0, 1e9, 'N*s/m')
SERVO_KP_ROT = _d('servo_kp_rot', 6e5, 'rotational servo stiffness', 1.0, 1e10, 'N*m/rad')
SERVO_KD_ROT = _d('servo_kd_rot', 8e3, 'rotational servo damping', 0.0, 1e9, 'N*m*s/rad')

PAYLOAD_MASS = _d('payload_mass', 100.0, 'known mock-up mass removed from the raw wrench', 0,
                  1e4, 'kg')
PAYLOAD_COM = _v('payload_com', [0.0, 0.0, -0.3], 'known mock-up centre of mass in the sensor '
                 'frame', -5, 5, 'm')
PAYLOAD_INERTIA = _v('payload_inertia', [6.0, 0, 0, 0, 6.0, 0, 0, 0, 6.0],
                     'known mock-up inertia about its COM, sensor frame, row-major 3x3', -1e5,
                     1e5, 'kg*m^2')
COMPENSATE_INERTIA = _b('compensate_inertia', True, "remove the payload's inertial load (from "
                        "the sensor frame's measured motion)")
PC_MODE = live(_s('pc_mode', 'standard', 'passivity controller: off (observer only), standard '
                  '(scalar damper) or optimal (per-axis damping closest to the undelayed '
                  'twist); a switch during a run is bumpless (see switch_fade)',
                  ['off', 'standard', 'optimal']))
SWITCH_FADE = _d('switch_fade', 0.2, 'a pc_mode switch during a run: the command continues the '
                 'last correction and the difference fades out over this time; switched on, '
                 'the deficit left while off is written off', 0, 10, 's')
BETA_MAX = _d('beta_max', 1.0, 'saturation of the damping beta', 0, 1e6, 'm/(N*s)')
FORCE_EPSILON = _d('force_epsilon', 1e-3, 'below this |F| no damping is applied (energy kept '
                   'pending)', 0, 1e3, 'N')
OBSERVER = _s('observer', 'channel', 'what the controller keeps passive: delay (the delay port, '
              'commanded twists) or channel (also the robot: measured mock-up twist)',
              ['delay', 'channel'])
PLANT_LAG_PERIODS = _i('plant_lag_periods', 5, 'channel observer: cycles before the damping '
                       'shows in the measured twist (that much dissipation is counted in '
                       'flight)', 0, 1000)
CORRECTION_RATE = _d('correction_rate', 2.0, 'channel observer: largest change of the linear '
                     'part of its correction per second', 1e-6, 1e6, 'm/s^2')
CORRECTION_ANGULAR_RATE = _d('correction_angular_rate', 0.2, 'channel observer: largest change '
                             'of the angular part of its correction per second', 1e-6, 1e6,
                             'rad/s^2')
CHANNEL_FORCE_MIN = _d('channel_force_min', 2.0, 'channel observer: it damps only while |F| is '
                       'at least this (above the sensor noise)', 0, 1e4, 'N')

NODE_PARAMETERS: dict[str, list[Spec]] = {
    'ft_sensor': [
        *GRAPH, GRAVITY, DIAG_PERIOD, INPUT_DEPTH,
        PAYLOAD_MASS, PAYLOAD_COM, PAYLOAD_INERTIA, COMPENSATE_INERTIA,
        _b('arm_payload', False, "the servicer's sensor (scenario capture): also remove the "
           "carried LWR's gravity wrench F_g(q) at its measured joints (arm/state); its "
           'inertial reaction stays: the admittance renders the bus alone'),
        NOISE_FORCE_STD, NOISE_TORQUE_STD, BIAS, FILTER_CUTOFF, RANGE_FORCE, RANGE_TORQUE,
        RESOLUTION_FORCE, RESOLUTION_TORQUE, OUTPUT_DECIMATION,
        _i('tare_samples', 100, 'samples averaged by the ~/tare service', 1, 100000),
    ],
    'satellite_dynamics': [
        *GRAPH, DIAG_PERIOD, INPUT_DEPTH,
        _s('integrator', 'euler', 'time integration of the free-floating body: euler '
           '(explicit), passive (explicit + energy observer and damper), reference (accurate)',
           ['euler', 'passive', 'reference']),
        _d('mass', 100.0, 'satellite mass m', 1e-3, 1e6, 'kg'),
        _v('inertia', [6.0, 0, 0, 0, 6.0, 0, 0, 0, 6.0],
           'inertia tensor I about the centre of mass, body frame, row-major 3x3',
           -1e6, 1e6, 'kg*m^2'),
        _v('initial_position', [1.35, 0.0, 1.2], 'initial centre-of-mass position (world)',
           -100, 100, 'm'),
        _v('initial_orientation', [1.0, 0.0, 0.0, 0.0],
           'initial attitude quaternion w, x, y, z (body to world)', -1, 1),
        _v('initial_twist', [0.0] * 6,
           'initial twist: linear velocity (world) and angular velocity (world axes)',
           -100, 100),
        _b('measurement_path', False, 'read the wrench from delay/wrench (set automatically '
           'from delay_channel.measurement_path)'),
    ],
    'delay_channel': [
        *GRAPH, DIAG_PERIOD, INPUT_DEPTH,
        *_delay_path('', 'command path (satellite -> robot)'),
        _b('measurement_path', False, 'also delay the measurement path: relay ft_sensor/wrench '
           'to delay/wrench, which satellite_dynamics then reads'),
        *_delay_path('measurement_', 'measurement path (FT -> satellite)'),
    ],
    'tdpa': [
        *GRAPH, DIAG_PERIOD, INPUT_DEPTH,
        PC_MODE, SWITCH_FADE, BETA_MAX, FORCE_EPSILON, OBSERVER,
        _v('mockup_com', [0.0, 0.0, -0.3], 'mock-up centre of mass in the sensor frame (to '
           'move the measured twist to the COM)', -5, 5, 'm'),
        PLANT_LAG_PERIODS, CORRECTION_RATE, CORRECTION_ANGULAR_RATE, CHANNEL_FORCE_MIN,
    ],
    'robot_plant': [
        *GRAPH, DIAG_PERIOD, INPUT_DEPTH,
        _s('plant', 'arm', 'the robot: carrier (6-DoF position-servoed mechanism), arm '
           '(KR-120-class 6-axis arm with DC-motor joint servos) or hall (two such arms in one '
           "world, the servicer's carrying the LWR: scenario capture)",
           ['carrier', 'arm', 'hall']),
        PLANT_BACKEND, ARM_LATENCY, ARM_SERVO_BANDWIDTH, CARRIER_LATENCY,
        _i('pipeline_depth', -1, 'lockstep: steps the plant may run ahead of the commands, at '
           'most the latency periods L of the plant (-1: L; 0: sequential); the data are '
           'identical at every depth', -1, 100),
        _d('duration', 2.0, 'simulated duration of the run; 0 runs until stopped', 0, 1e6, 's'),
        SUBSTEPS,
        _d('lockstep_timeout', 0.5, 'wall time to wait for a step command before re-sending it '
           '(a loss; a loop slower than this for a moment, e.g. CPU taken by a process '
           'starting, is answered from cache and changes nothing)',
           1e-3, 60, 's'),
        _i('lockstep_max_retries', 4, 're-sends of a step before advancing with the held command',
           0, 1000),
        _i('realtime_max_catchup', 10, 'realtime: most due steps one late tick runs; beyond, '
           'the rest are skipped and counted (an overrun) and the clock moves on', 1, 10000),
        _d('watchdog_timeout', 1.0, 'wall time without a valid command (once the run is going) '
           'before the protective stop', 0.01, 600, 's'),
        _d('max_speed', 0.5, 'safety limit: commanded mock-up speed', 0.0, 100, 'm/s'),
        _d('max_angular_speed', 1.0, 'safety limit: commanded angular speed', 0.0, 100, 'rad/s'),
        _d('max_acceleration', 5.0, 'safety limit: commanded acceleration', 0.0, 1e4, 'm/s^2'),
        _d('max_angular_acceleration', 10.0, 'safety limit: commanded angular acceleration',
           0.0, 1e4, 'rad/s^2'),
        _d('max_contact_force', 2000.0, 'safety limit: contact force on the mock-up', 0.0, 1e6,
           'N'),
        _d('stop_deceleration', 0.5, 'protective stop: linear deceleration', 1e-3, 100, 'm/s^2'),
        _d('stop_angular_deceleration', 1.0, 'protective stop: angular deceleration', 1e-3, 100,
           'rad/s^2'),
        _d('startup_timeout', 30.0, 'wall time to wait for the rest of the graph', 0.1, 600, 's'),
        _s('wait_for_nodes', 'graph', "comma-separated node names to wait for before step 0 "
           "('graph': the loop's other nodes and the recorder; empty: none)"),
        _v('initial_twist', [0.0] * 6, 'initial twist of the mock-up COM: linear velocity '
           '(world), angular velocity (world axes); the run starts in steady motion', -100, 100),
        MOCKUP_MASS, MOCKUP_INERTIA, MOCKUP_COM, MOCKUP_SIZE, PLANT_INITIAL_POSITION,
        PLANT_INITIAL_ORIENTATION, CONTACT_ENABLED, CONTACT_POSITION, CONTACT_STIFFNESS,
        CONTACT_DAMPING,
        Spec('push_schedule', DOUBLE_ARRAY, [0.0] * 8,
             'scripted pushes on the mock-up COM, groups of (start s, duration s, fx, fy, fz, '
             'tx, ty, tz) in world axes; duration 0: none', -1e5, 1e5),
        _s('push_profile', 'constant', 'shape of every push', ['constant', 'half_sine']),
        SERVO_KP_LIN, SERVO_KD_LIN, SERVO_KP_ROT, SERVO_KD_ROT,
        *HALL_SERVICER,
        _d('display_rate', 30.0, 'rate of the display topics for viewers (joint_states, '
           'hall/markers; robot_description once), decimated from the loop: every '
           'round(1/(rate*T)) steps; 0: off (docs/display.md)', 0.0, 1e4, 'Hz'),
    ],
    'servicer_arm': [
        *GRAPH, DIAG_PERIOD, INPUT_DEPTH,
        MOCKUP_COM, MOCKUP_SIZE,
        _v('bus_com', [0.0, 0.0, 0.6], "the servicer bus's centre of mass in the servicer's "
           "sensor frame (robot_plant's servicer_bus_com)", -5, 5, 'm'),
        _v('rest_joints', [0.0, 0.7, 0.0, 1.7, 0.0, 1.0, 0.0], "the IK's null-space rest "
           'posture (the nominal grasp)', -10, 10, 'rad'),
        _d('approach_speed', 0.05, 'approach velocity limit of the gripper to the pre-grasp '
           'point', 1e-4, 1.0, 'm/s'),
        _d('insert_speed', 0.02, 'velocity limit from the pre-grasp point onto the handle',
           1e-4, 1.0, 'm/s'),
        _d('tracker_alpha', 0.05, "the pose tracker's alpha (alpha-beta filter)", 1e-4, 1.0),
        _d('camera_noise_position', 0.0, "camera: the client pose's position noise (sigma per "
           'axis)', 0.0, 1.0, 'm'),
        _d('camera_noise_angle', 0.0, "camera: the client pose's rotation noise (sigma per "
           'axis)', 0.0, 1.0, 'rad'),
        _d('camera_latency', 0.0, 'camera: latency of the measured pose (whole steps)', 0.0,
           10.0, 's'),
        _d('camera_period', 0.0, 'camera: frame period (whole steps; 0: every step)', 0.0,
           10.0, 's'),
    ],
    'recorder': [
        *GRAPH,
        _s('bag_dir', '', 'bag directory to create (must not exist)'),
        _s('scenario', '', 'scenario name stored in the bag'),
        _s('run_parameters_file', '', 'YAML file of the run\'s effective parameters, stored in the bag'),
        _d('flush_interval', 0.5, 'the bag on disk is at most this old (wall time)', 0.01, 10, 's'),
        _s('topics', '', 'comma-separated topics to record (empty: the whole graph)'),
    ],
}


# --- the blocks' parameters (typed configs of them: config.blocks) --------------------------
def _optional(name, n, description, lo, hi, unit=''):
    """n values, or None: derived by the block (the description says how)."""
    return Spec(name, DOUBLE_ARRAY, None, description, lo, hi, length=n, unit=unit,
                optional=True)


def _per_axis(spec: Spec) -> Spec:
    """The scalar ``spec`` as 3 values, one per axis x, y, z (same range)."""
    return dataclasses.replace(spec, type=DOUBLE_ARRAY, default=[spec.default] * 3, length=3,
                               description=spec.description + ' (x, y, z)')


STREAM_SEED = _i('seed', 0, "seed of the block's random streams (a node derives it from the "
                 "graph's seed)", 0, None)
BOX_INERTIA = dataclasses.replace(MOCKUP_INERTIA, default=None, optional=True,
                                  description=MOCKUP_INERTIA.description + '; None: a uniform box')

ARM_PLANT: list[Spec] = [
    dataclasses.replace(PLANT_BACKEND, name='backend'),
    CONTROL_PERIOD, SUBSTEPS, MOCKUP_MASS, MOCKUP_SIZE, MOCKUP_COM, BOX_INERTIA,
    CONTACT_ENABLED, CONTACT_POSITION, CONTACT_STIFFNESS, CONTACT_DAMPING,
    PLANT_INITIAL_POSITION, PLANT_INITIAL_ORIENTATION,
    _v('initial_joints', [0.0, -math.pi / 2, math.pi / 2, 0.0, math.pi / 2, 0.0],
       'IK seed of the initial pose (KUKA HOME with A5 = 90 deg, flange down: '
       'description.FLANGE_DOWN)', -10, 10, 'rad'),
    dataclasses.replace(ARM_LATENCY, name='latency_periods'),
    dataclasses.replace(ARM_SERVO_BANDWIDTH, name='servo_bandwidth'),
    _d('servo_damping', 1.0, 'damping ratio of the designed joint position-loop poles', 0.01, 10),
    _optional('servo_kp', 6, 'joint position gains (None: designed from servo_bandwidth)',
              0, 1e9, 'V/rad'),
    _optional('servo_kd', 6, 'joint velocity gains, > -Ke*N (None: designed)', -1e9, 1e9,
              'V*s/rad'),
    _b('gravity_feedforward', True, 'voltage feed-forward R*i of the nominal gravity torque at '
       'the target'),
    _b('friction_feedforward', True, 'voltage feed-forward of the friction model at the target '
       'speed'),
    _optional('joint_lower', 6, "lower joint limits (None: the description's ranges)", -20, 20,
              'rad'),
    _optional('joint_upper', 6, "upper joint limits (None: the description's ranges)", -20, 20,
              'rad'),
    _optional('joint_velocity_limit', 6, "joint speed limits (None: the description's rated "
              'speeds)', 1e-3, 100, 'rad/s'),
    _v('workspace_min', [0.7, -1.2, 0.6], 'lower corner of the box the set-point of S is kept in',
       -100, 100, 'm'),
    _v('workspace_max', [2.3, 1.2, 2.2], 'upper corner of that box', -100, 100, 'm'),
    _d('joint_margin', math.radians(1.0), 'joint targets are kept this far inside the joint '
       'range', 0, 0.5, 'rad'),
    _d('velocity_scale', 1.0, 'fraction of the joint speed limits allowed to the IK', 0.01, 1),
    _d('ik_damping', 0.05, 'largest damping lambda of the damped least squares (near a '
       'singularity)', 0, 10),
    _d('ik_manipulability_threshold', 0.1, 'the IK damps below this manipulability, relative to '
       'the initial pose', 0, 1),
]

CARRIER_PLANT: list[Spec] = [
    CONTROL_PERIOD, SUBSTEPS, MOCKUP_MASS, MOCKUP_SIZE, MOCKUP_COM, BOX_INERTIA,
    CONTACT_ENABLED, dataclasses.replace(CONTACT_POSITION, default=0.315),
    CONTACT_STIFFNESS, CONTACT_DAMPING, SERVO_KP_LIN, SERVO_KD_LIN, SERVO_KP_ROT, SERVO_KD_ROT,
    dataclasses.replace(PLANT_INITIAL_POSITION, default=[0.0, 0.0, 1.5]),
    PLANT_INITIAL_ORIENTATION,
    dataclasses.replace(CARRIER_LATENCY, name='latency_periods'),
]

FT_SENSOR_MODEL: list[Spec] = [
    CONTROL_PERIOD, BIAS,
    # the sensor's own noise stage; ft_sensor adds its noise in FtCompensation instead
    dataclasses.replace(NOISE_FORCE_STD, default=0.0),
    dataclasses.replace(NOISE_TORQUE_STD, default=0.0),
    dataclasses.replace(FILTER_CUTOFF, name='cutoff_hz'),
    _per_axis(RANGE_FORCE), _per_axis(RANGE_TORQUE),
    _per_axis(RESOLUTION_FORCE), _per_axis(RESOLUTION_TORQUE),
    OUTPUT_DECIMATION, STREAM_SEED,
]

FT_COMPENSATION: list[Spec] = [
    PAYLOAD_MASS, PAYLOAD_COM, PAYLOAD_INERTIA, GRAVITY, COMPENSATE_INERTIA,
    NOISE_FORCE_STD, NOISE_TORQUE_STD, STREAM_SEED,
]

PASSIVITY: list[Spec] = [
    CONTROL_PERIOD, PC_MODE, BETA_MAX, FORCE_EPSILON, OBSERVER, PLANT_LAG_PERIODS,
    CORRECTION_RATE, CHANNEL_FORCE_MIN, CORRECTION_ANGULAR_RATE,
]

DELAY_MODEL: list[Spec] = [
    CONTROL_PERIOD, *DELAY_PATH,
    _s('jitter_kind', 'uniform', 'distribution of the jitter: uniform, or normal (mean J/2, '
       'sigma J/4, truncated to 0..J)', ['uniform', 'normal']),
    STREAM_SEED,
]

# --- telepresence (blocks.telepresence): operator, haptic device, bilateral TDPA, space link,
# slave tool; their nodes come later, so these are kept apart from BLOCK_PARAMETERS ----------
OPERATOR: list[Spec] = [
    CONTROL_PERIOD,
    _s('model', 'arm', "the operator: arm (two-link arm, Hill-type muscles, delayed stretch "
       "reflex) or msd (mass-spring-damper, msd_*)", ['arm', 'msd']),
    live(_d('co_contraction', 0.03, 'tonic activation c0 of every muscle (sets the arm\'s '
            'stiffness; the reflex gain scales with it)', 0, 1)),
    live(_v('target', [0.0, 0.0, 0.0], 'hand target of the reach-and-hold intention (device '
            'frame)', -0.5, 0.5, 'm')),
    live(_d('reach_duration', 0.8, 'a new target is reached along a minimum-jerk path of this '
            'duration', 0.01, 10, 's')),
    _d('reflex_delay', 0.025, 'delay of the stretch reflex (short-latency, spinal)', 0, 0.2, 's'),
    _d('reflex_gain', 16.0, 'stretch reflex: activation change per unit fibre stretch, times '
       'the tonic activation', 0, 200),
    _d('reflex_velocity', 0.02, 'stretch reflex: velocity sensitivity (spindle), the reflex '
       'signal is l + reflex_velocity * dl/dt', 0, 1, 's'),
    _d('fiber_length', 0.9, 'normalised fibre length of every muscle at the nominal posture',
       0.55, 1.2),
    _d('fiber_damping', 0.06, 'passive fibre damping, in F_max per v_max', 0, 1),
    _v('posture', [-0.4, 2.0], 'shoulder and elbow angles of the nominal posture (the hand at '
       'the device origin)', -3.2, 3.2, 'rad'),
    _d('grip_stiffness', 20000.0, 'stiffness of the grasp between hand and handle', 10, 1e6,
       'N/m'),
    _d('grip_damping', 40.0, 'damping of the grasp between hand and handle', 0, 1e4, 'N*s/m'),
    _d('msd_mass', 0.55, 'msd operator (and the arm out of its plane): hand mass', 0.01, 100,
       'kg'),
    _d('msd_damping', 6.5, 'msd operator: damping to the target', 0, 1e4, 'N*s/m'),
    _d('msd_stiffness', 135.0, 'msd operator: stiffness to the target', 0, 1e5, 'N/m'),
]
DEVICE_FORCE_LIMIT = _d('force_limit', 12.0, 'largest force the device displays (the command '
                        'is scaled down to it)', 0.01, 1e3, 'N')
HAPTIC_DEVICE: list[Spec] = [
    CONTROL_PERIOD,
    _d('device_mass', 0.2, 'effective mass of the handle', 1e-3, 100, 'kg'),
    _d('device_damping', 0.5, 'viscous damping of the mechanism', 0, 1e3, 'N*s/m'),
    _d('workspace_radius', 0.08, 'workspace: radius of the cylinder about z', 1e-3, 10, 'm'),
    _d('workspace_height', 0.11, 'workspace: height of the cylinder (centred)', 1e-3, 10, 'm'),
    _d('wall_stiffness', 1e4, 'stiffness of the workspace walls', 0, 1e7, 'N/m'),
    _d('wall_damping', 20.0, 'damping of the workspace walls (>= stiffness*T/2: passive when '
       'sampled)', 0, 1e5, 'N*s/m'),
    DEVICE_FORCE_LIMIT,
    _v('initial_position', [0.0, 0.0, 0.0], 'initial handle position (device frame)', -10, 10,
       'm'),
]
BILATERAL_TDPA: list[Spec] = [
    CONTROL_PERIOD,
    live(_s('pc_mode', 'standard', 'passivity controllers of both ends: off (observers only), '
            'standard (scalar alpha, beta), optimal (the slave\'s beta per axis, towards the '
            'drift-corrected velocity)', ['off', 'standard', 'optimal'])),
    DEVICE_FORCE_LIMIT,
    _s('master_observer', 'exact', "master's port energy per step: exact (T*F*(v_f + c*F), "
       "the device's velocity over the step from its free velocity v_f and compliance c = "
       "T/M) or sampled (T*F*v at the step's start: misses T^2*F*dF/M, which sustains a "
       "chattering contact)", ['exact', 'sampled']),
    _b('drift_compensation', True, "the slave adds k*(x_master - x_set) to its velocity while "
       'the passivity margin pays for it'),
    _d('drift_gain', 2.0, 'gain k of the drift-correcting velocity', 0, 1e3, '1/s'),
    _d('drift_speed_max', 0.05, 'largest drift-correcting speed', 0, 10, 'm/s'),
    _d('drift_contact_force', 0.2, 'the drift gain is scaled by F0/(F0 + |F_s|): full in free '
       'space, faded out in contact (0: never faded)', 0, 1e3, 'N'),
    _d('beta_max', 1.0, 'optimal mode: per-axis bound of beta (a remainder is dissipated by a '
       'scalar beta)', 0, 1e6, 'm/(N*s)'),
    _d('force_epsilon', 1e-3, 'optimal mode: axes with a smaller force get no beta', 0, 1e3,
       'N'),
]
# one direction of the space link: the delay model with a geostationary hop's defaults
SPACE_LINK_DEFAULTS = {'delay_ms': 300.0, 'variation_ms': 50.0, 'variation_kind': 'random',
                       'variation_period': 10.0, 'jitter_ms': 20.0, 'loss_probability': 0.01,
                       'loss_burst_length': 5.0, 'initial_fill': 'zero'}
SPACE_LINK: list[Spec] = [dataclasses.replace(s, default=SPACE_LINK_DEFAULTS[s.name],
                                              live=s.name in DELAY_LIVE)
                          if s.name in SPACE_LINK_DEFAULTS else s for s in DELAY_MODEL]
TOOL_SLAVE: list[Spec] = [
    CONTROL_PERIOD,
    _d('lag', 0.01, "time constant of the robot's first-order set-point filter (0: none)", 0,
       10, 's'),
    _v('initial_position', [0.0, 0.0, 0.0], 'initial tool position (slave frame)', -10, 10, 'm'),
    live(_s('environment', 'wall', 'free space, or a wall facing -x', ['free', 'wall'])),
    live(_d('wall_position', 0.03, 'x of the wall face (slave frame)', -10, 10, 'm')),
    dataclasses.replace(CONTACT_STIFFNESS, name='wall_stiffness', description='wall stiffness'),
    dataclasses.replace(CONTACT_DAMPING, name='wall_damping', description='wall damping (while '
                        'in contact; the wall never pulls; >= stiffness*T/2: passive when '
                        'sampled)'),
]
TELEPRESENCE_BLOCKS: dict[str, list[Spec]] = {
    'operator': OPERATOR, 'haptic_device': HAPTIC_DEVICE, 'bilateral_tdpa': BILATERAL_TDPA,
    'space_link': SPACE_LINK, 'tool_slave': TOOL_SLAVE,
}

BLOCK_PARAMETERS: dict[str, list[Spec]] = {
    'arm_plant': ARM_PLANT, 'carrier_plant': CARRIER_PLANT,
    'ft_sensor_model': FT_SENSOR_MODEL, 'ft_compensation': FT_COMPENSATION,
    'passivity': PASSIVITY, 'delay_model': DELAY_MODEL,
}


def resolved_input_depth(values: dict[str, Any]) -> int:
    """``input_depth`` with 0 resolved by the timing (lockstep 100, realtime 1)."""
    depth = int(values.get('input_depth', 0))
    return depth or (1 if values.get('timing') == 'realtime' else 100)


def known_anywhere(name: str) -> bool:
    """A parameter some node of the graph declares."""
    return any(name == s.name for specs in NODE_PARAMETERS.values() for s in specs)


def spec_of(node: str, name: str) -> Spec:
    for s in NODE_PARAMETERS[node]:
        if s.name == name:
            return s
    raise KeyError(name)


def validate_node(node: str, values: dict[str, Any]) -> dict[str, Any]:
    """Defaults overlaid with ``values``, validated. Unknown names raise ParameterError."""
    if node not in NODE_PARAMETERS:
        raise ParameterError(f"unknown node '{node}'; nodes: {', '.join(NODE_PARAMETERS)}")
    specs = {s.name: s for s in NODE_PARAMETERS[node]}
    unknown = sorted(set(values) - set(specs) - {'use_sim_time'})
    if unknown:
        raise ParameterError(f"unknown parameter '{node}.{unknown[0]}'; "
                             f"{node} has: {', '.join(specs)}")
    out = {}
    for name, spec in specs.items():
        out[name] = spec.validate(values.get(name, spec.default), node)
    return out


def defaults(node: str) -> dict[str, Any]:
    return {s.name: s.default for s in NODE_PARAMETERS[node]}

