"""The loop as one table: its blocks (one node each), their input and output ports and
the topic on each port (``wire.topics``: name, type, layout). Pure.

Read by the nodes (subscriptions and publishers), the composed mode, the recorder's
topic list, the plant's start-up gate (consumers per topic) and the analysis.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from oossim_ros.wire import topics as t
from oossim_ros.wire.topics import FRAME_SENSOR, FRAME_WORLD, Topic


@dataclass(frozen=True)
class Port:
    topic: Topic
    frame: str = FRAME_WORLD
    group: str = 'step'      # input: the ports of a group are matched by stamp and computed
    #                          together ('' : not a step input, the node's own callback)
    when: str = ''           # present only if this parameter of the block is true ('name')
    #                          or has this value ('name=value')
    unless: str = ''         # present only if it is false
    per_step: bool = True    # output: one message per step (False: on change / on events)
    value: str = ''          # input: 'attitude' delivers a pose's quaternion (w, x, y, z)

    def present(self, params: Mapping[str, Any]) -> bool:
        if self.unless and params.get(self.unless):
            return False
        if not self.when:
            return True
        name, eq, value = self.when.partition('=')
        return params.get(name) == value if eq else bool(params.get(name))


@dataclass(frozen=True)
class Block:
    node: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]


# Signal flow of DESIGN §2: robot -> FT sensor -> satellite -> delay -> TDPA -> robot.
BLOCKS: tuple[Block, ...] = (
    Block('ft_sensor',
          inputs=(Port(t.TCP_POSE, value='attitude'), Port(t.TCP_TWIST), Port(t.TCP_ACCEL),
                  Port(t.FT_RAW, FRAME_SENSOR)),
          outputs=(Port(t.FT_WRENCH),)),
    Block('satellite_dynamics',
          inputs=(Port(t.FT_WRENCH, unless='measurement_path'),
                  Port(t.DELAY_WRENCH, when='measurement_path')),
          outputs=(Port(t.SAT_TWIST), Port(t.SAT_POSE), Port(t.SAT_RECORD, t.FRAME_SATELLITE))),
    Block('delay_channel',
          inputs=(Port(t.SAT_TWIST),
                  # a half step ahead of the command path: the satellite needs the wrench
                  # of step k before it publishes its twist of step k
                  Port(t.FT_WRENCH, group='measurement', when='measurement_path'),
                  # realtime: the command age the plant applied (transport lag estimate)
                  Port(t.PLANT_RECORD, group='', when='timing=realtime')),
          outputs=(Port(t.DELAY_TWIST), Port(t.DELAY_RECORD),
                   Port(t.DELAY_WRENCH, when='measurement_path'))),
    Block('tdpa',
          inputs=(Port(t.FT_WRENCH), Port(t.SAT_TWIST), Port(t.DELAY_TWIST),
                  Port(t.TCP_POSE, value='attitude'), Port(t.TCP_TWIST)),
          outputs=(Port(t.TDPA_TWIST), Port(t.TDPA_RECORD))),
    Block('robot_plant',
          inputs=(Port(t.TDPA_TWIST),),
          outputs=(Port(t.FT_RAW, FRAME_SENSOR), Port(t.TCP_POSE), Port(t.TCP_TWIST),
                   Port(t.TCP_ACCEL), Port(t.PLANT_RECORD), Port(t.ROBOT_STATUS, per_step=False),
                   Port(t.CLOCK))),
)
BY_NODE = {b.node: b for b in BLOCKS}
PLANT = 'robot_plant'        # owns the simulated time; the others step on its messages
# Published by every node besides its ports (not per step).
NODE_TOPICS = (t.DIAGNOSTICS, t.PARAMETERS, t.PARAMETER_CHANGES)


def inputs(node: str, params: Mapping[str, Any] = {}) -> list[Port]:
    return [p for p in BY_NODE[node].inputs if p.present(params)]


def outputs(node: str, params: Mapping[str, Any] = {}) -> list[Port]:
    return [p for p in BY_NODE[node].outputs if p.present(params)]


def _unique(seq):
    return list(dict.fromkeys(seq))


# Every topic the graph publishes (the recorder's default list) and those published once
# per step (lockstep) in every configuration (delay/wrench only with the measurement path).
ALL: list[Topic] = _unique([p.topic for b in BLOCKS for p in b.outputs] + list(NODE_TOPICS))
PER_STEP: list[Topic] = _unique(p.topic for b in BLOCKS for p in b.outputs
                                if p.per_step and not p.when)
ANY_STEP: list[Topic] = _unique(p.topic for b in BLOCKS for p in b.outputs if p.per_step)


def consumers(params_by_node: Mapping[str, Mapping[str, Any]] = {}) -> dict[Topic, int]:
    """Loop subscribers per topic (recorder aside) with the nodes' parameters (default:
    the blocks' defaults, where every ``when`` is off)."""
    out: dict[Topic, int] = {}
    for b in BLOCKS:
        for p in inputs(b.node, params_by_node.get(b.node, {})):
            if p.group:
                out[p.topic] = out.get(p.topic, 0) + 1
    return out


def peers(node: str) -> list[str]:
    """The loop's other nodes."""
    return [b.node for b in BLOCKS if b.node != node]


class _States:
    """The stepper's sink in the pure loop: the states published, in order, with their
    outputs (taken when published: a pipelined plant runs ahead)."""

    def __init__(self):
        self.stepper = None
        self.due: list[tuple[int, dict]] = []

    def publish_state(self, k: int) -> None:
        self.due.append((k, self.stepper.state_outputs(k)))

    def resend(self, k: int) -> None: ...
    def before_advance(self, k: int) -> None: ...
    def step_done(self, k: int) -> None: ...
    def status_changed(self, k: int) -> None: ...
    def log(self, level: str, text: str) -> None: ...


def run_pure(params: Mapping[str, Mapping[str, Any]], steps: int | None = None,
             record: bool = True) -> dict[Topic, Any]:
    """The graph's lockstep computation in one Python loop, no ROS: state k of the plant,
    then every block's groups as their inputs stamped k are in, the command back to the
    plant. ``params``: every node's validated parameters (``run_config.compose``);
    ``steps`` (default: the plant's duration). Returns {topic: array (steps, fields)}
    of every per-step output (``record``), /clock aside."""
    import numpy as np

    from oossim_ros.blocks.delay.step import DelayStep
    from oossim_ros.blocks.ft_sensor.step import FtSensorStep
    from oossim_ros.blocks.passivity.step import TdpaStep
    from oossim_ros.blocks.robot.step import robot_stepper
    from oossim_ros.blocks.satellite.step import SatelliteStep

    logic = {'ft_sensor': FtSensorStep, 'satellite_dynamics': SatelliteStep,
             'delay_channel': DelayStep, 'tdpa': TdpaStep}
    states = _States()
    plant_p = dict(params[PLANT])
    if steps is not None:
        plant_p['duration'] = steps * plant_p['control_period']
    stepper = states.stepper = robot_stepper(plant_p, states)
    groups = []              # (step function, {input name: attitude?}) per block group
    for b in BLOCKS:
        if b.node == PLANT:
            continue
        obj = logic[b.node](dict(params[b.node]), {})
        by_group: dict[str, dict[str, bool]] = {}
        for port in inputs(b.node, params[b.node]):
            if port.group:
                by_group.setdefault(port.group, {})[port.topic.name] = port.value == 'attitude'
        for g, ports in by_group.items():
            groups.append((getattr(obj, 'step' if g == 'step' else f'step_{g}'), ports))
    out: dict[Topic, list] = {}
    attitude = [6, 3, 4, 5]                 # PoseStamped fields -> w, x, y, z
    stepper.start(0.0)                      # wall time stands still: no re-send, no watchdog
    while states.due:
        k, state = states.due.pop(0)
        # what a node receives: the fields as float64, a fresh array (as decoded CDR)
        bus = {tp.name: np.array(t.floats(f)) for tp, f in state.items()}
        produced = dict(state) if record else {}
        waiting = list(groups)
        while waiting:
            ready = [g for g in waiting if all(n in bus for n in g[1])]
            if not ready:
                raise RuntimeError(f'the loop table has a cycle at step {k}')
            for fn, ports in ready:
                res = fn(k, {n: bus[n][attitude] if att else bus[n] for n, att in ports.items()})
                for tp, fields in res.items():
                    bus[tp.name] = np.array(t.floats(fields))
                if record:
                    produced.update(res)
                waiting.remove((fn, ports))
        if record:
            for tp, fields in produced.items():
                out.setdefault(tp, []).append(t.floats(fields))
        if not stepper.finished:
            stepper.on_command(stepper.stamp(k), bus[t.TDPA_TWIST.name], 0.0)
    return {tp: np.array(v) for tp, v in out.items()}
