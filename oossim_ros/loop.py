"""The loop as one table: its blocks (one node each), their input and output ports and
the topic on each port (``wire.topics``: name, type, layout). Pure.

Read by the nodes (subscriptions and publishers), the composed mode, the recorder's
topic list, the plant's start-up gate (consumers per topic) and the analysis.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from oossim_ros.wire import topics as t
from oossim_ros.wire.topics import FRAME_SENSOR, FRAME_WORLD, SERVICER, Topic

SERVICER_PARAM = 'servicer'    # the graph-wide parameter that adds the servicer side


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



def _s(topic: Topic) -> Topic:
    return t.within(SERVICER, topic)


@dataclass(frozen=True)
class Block:
    node: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]


# The signal flow: robot -> FT sensor -> satellite -> delay -> TDPA -> robot.
BLOCKS: tuple[Block, ...] = (
    Block('ft_sensor',
          inputs=(Port(t.TCP_POSE, value='attitude'), Port(t.TCP_TWIST), Port(t.TCP_ACCEL),
                  Port(t.FT_RAW, FRAME_SENSOR),
                  # the servicer's: the carried arm's joints (its weight comes out)
                  Port(t.ARM_STATE, when='arm_payload')),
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
          # the hall (graph-wide 'servicer'): the command is the three of a step, in order
          inputs=(Port(t.TDPA_TWIST), Port(_s(t.TDPA_TWIST), when=SERVICER_PARAM),
                  Port(_s(t.ARM_COMMAND), when=SERVICER_PARAM)),
          outputs=(Port(t.FT_RAW, FRAME_SENSOR), Port(t.TCP_POSE), Port(t.TCP_TWIST),
                   Port(t.TCP_ACCEL), Port(t.PLANT_RECORD),
                   Port(_s(t.ARM_STATE), when=SERVICER_PARAM),
                   Port(_s(t.FT_RAW), FRAME_SENSOR, when=SERVICER_PARAM),
                   Port(_s(t.TCP_POSE), when=SERVICER_PARAM), Port(_s(t.TCP_TWIST), when=SERVICER_PARAM),
                   Port(_s(t.TCP_ACCEL), when=SERVICER_PARAM),
                   Port(_s(t.PLANT_RECORD), when=SERVICER_PARAM),
                   Port(t.ROBOT_STATUS, per_step=False), Port(t.CLOCK),
                   # display topics (display_rate; docs/display.md): never per step
                   Port(t.ROBOT_DESCRIPTION, per_step=False), Port(t.JOINT_STATES, per_step=False),
                   Port(_s(t.ROBOT_DESCRIPTION), per_step=False, when=SERVICER_PARAM),
                   Port(_s(t.JOINT_STATES), per_step=False, when=SERVICER_PARAM))),
)
# The capture's servicer side (graph-wide parameter 'servicer'): the chain's blocks again,
# under the namespace SERVICER (their topics resolve there), and the arm's command node.
CHAIN = ('ft_sensor', 'satellite_dynamics', 'delay_channel', 'tdpa')
SERVICER_BLOCKS: tuple[Block, ...] = (
    Block('servicer_arm',
          inputs=(Port(t.SAT_POSE), Port(_s(t.SAT_POSE)), Port(_s(t.ARM_STATE))),
          outputs=(Port(_s(t.ARM_COMMAND)),)),
)
BY_NODE = {b.node: b for b in BLOCKS + SERVICER_BLOCKS}
PLANT = 'robot_plant'        # owns the simulated time; the others step on its messages
# Published by every node besides its ports (not per step).
NODE_TOPICS = (t.DIAGNOSTICS, t.PARAMETERS, t.PARAMETER_CHANGES)
# Published by the recorder (not per step): the hall's markers at robot_plant's
# display_rate, built by its display tap from the records it receives anyway (no reader
# more on any loop topic, no work in the loop's processes: ros.display).
RECORDER_OUTPUTS = (t.HALL_MARKERS,)


def inputs(node: str, params: Mapping[str, Any] = {}) -> list[Port]:
    return [p for p in BY_NODE[node].inputs if p.present(params)]


def outputs(node: str, params: Mapping[str, Any] = {}) -> list[Port]:
    return [p for p in BY_NODE[node].outputs if p.present(params)]


def _unique(seq):
    return list(dict.fromkeys(seq))


# Every topic the graph publishes (the recorder's default list) and those published once
# per step (lockstep) in every configuration (delay/wrench only with the measurement path).
ALL: list[Topic] = _unique([p.topic for b in BLOCKS for p in b.outputs
                            if p.when != SERVICER_PARAM] + list(NODE_TOPICS) +
                           list(RECORDER_OUTPUTS))
PER_STEP: list[Topic] = _unique(p.topic for b in BLOCKS for p in b.outputs
                                if p.per_step and not p.when)
ANY_STEP: list[Topic] = _unique(p.topic for b in BLOCKS for p in b.outputs
                                if p.per_step and p.when != SERVICER_PARAM)


def graph(servicer: bool = False) -> list[tuple[str, Block, str]]:
    """The graph's nodes: (key, block, namespace); the key is the node's parameter section
    (``servicer/ft_sensor``: the servicer's, run_config.compose)."""
    out = [(b.node, b, '') for b in BLOCKS]
    if servicer:
        out += [(f'{SERVICER}/{n}', BY_NODE[n], SERVICER) for n in CHAIN]
        out += [(b.node, b, '') for b in SERVICER_BLOCKS]
    return out


def resolved(topic: Topic, namespace: str) -> Topic:
    """A node's topic as the root namespace sees it (``/clock`` stays)."""
    return t.within(namespace, topic) if namespace and not topic.name.startswith('/') else topic


def recorded(servicer: bool = False) -> list[Topic]:
    """What the recorder records by default: every topic of the graph."""
    if not servicer:
        return list(ALL)
    out = [resolved(p.topic, ns) for _, b, ns in graph(True) for p in b.outputs]
    out += [resolved(x, ns) for ns in ('', SERVICER) for x in NODE_TOPICS]
    return _unique(out + list(RECORDER_OUTPUTS))


def recorded_per_step(servicer: bool = False) -> list[Topic]:
    """The recorded topics published once per step (the recorder drops repeats of them)."""
    return _unique(resolved(p.topic, ns) for _, b, ns in graph(servicer) for p in b.outputs
                   if p.per_step and (servicer or p.when != SERVICER_PARAM))


# what the capture's nodes are started with besides the blocks' defaults
SERVICER_SETTINGS = {PLANT: {SERVICER_PARAM: True}, f'{SERVICER}/ft_sensor': {'arm_payload': True}}


def consumers(params_by_node: Mapping[str, Mapping[str, Any]] = {},
              servicer: bool = False) -> dict[Topic, int]:
    """Loop subscribers per topic (recorder aside) with the nodes' parameters by key
    (default: the blocks' defaults, where every ``when`` is off)."""
    out: dict[Topic, int] = {}
    for key, b, ns in graph(servicer):
        p_node = dict(SERVICER_SETTINGS.get(key, {}) if servicer else {})
        p_node.update(params_by_node.get(key, {}))
        for p in inputs(b.node, p_node):
            if p.group:
                topic = resolved(p.topic, ns)
                out[topic] = out.get(topic, 0) + 1
    return out


def peers(node: str) -> list[str]:
    """The loop's other nodes."""
    return [b.node for b in BLOCKS if b.node != node]


def plant_command(params: Mapping[str, Any]) -> list[Topic]:
    """The plant's command inputs in order (their values concatenated are the command)."""
    return [p.topic for p in inputs(PLANT, params) if p.group]
