"""The graph's lockstep computation in one Python loop, no ROS: the plant's stepper and
every block's runner (``BlockRunner``) on a ``LocalBus``, in the order the graph's
messages take. Its data equal the node graph's bags bit for bit (tested)."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from oossim_ros import loop
from oossim_ros.runner.block_runner import BlockRunner
from oossim_ros.runner.local_bus import LocalBus
from oossim_ros.runner.plant_stepper import robot_stepper
from oossim_ros.runner.steps import step_class
from oossim_ros.wire.stamp_sync import StampSync
from oossim_ros.wire.topics import CLOCK, Topic


class _StateSink:
    """The stepper's sink: each new state's outputs onto the bus."""

    def __init__(self, emit):
        self.emit, self.stepper = emit, None

    def publish_state(self, k: int) -> None:
        stamp = self.stepper.stamp(k)
        for topic, fields in self.stepper.state_outputs(k).items():
            self.emit(topic, stamp, fields)

    def resend(self, k: int) -> None: ...
    def before_advance(self, k: int) -> None: ...
    def step_done(self, k: int) -> None: ...
    def status_changed(self, k: int) -> None: ...
    def log(self, level: str, text: str) -> None: ...


def run_pure(params: Mapping[str, Mapping[str, Any]], steps: int | None = None,
             record: bool = True) -> dict[Topic, np.ndarray]:
    """``params``: every node's validated parameters by section (``run_config.compose``);
    ``steps`` (default: the plant's duration). Returns {topic: array (steps + 1, fields)}
    of every per-step output (``record``; the servicer's under its namespace), /clock
    aside."""
    plant_p = dict(params[loop.PLANT])
    if steps is not None:
        plant_p['duration'] = steps * plant_p['control_period']
    bus = LocalBus()
    out: dict[Topic, list] = {}

    def emit(topic: Topic, stamp: int, fields) -> None:
        values = tuple(fields)
        if record:
            out.setdefault(topic, []).append(values)
        bus.publish(topic.name, (stamp, values))

    sink = _StateSink(emit)
    stepper = sink.stepper = robot_stepper(plant_p, sink)
    period_ns = stepper.period_ns
    for key, block, ns in loop.graph(plant_p['servicer']):
        if block.node == loop.PLANT:
            continue
        p = dict(params[key])
        runner = BlockRunner(block.node, p, step_class(block.node)(p), period_ns)
        names = {port.topic: loop.resolved(port.topic, ns) for port in runner.outputs}

        def deliver(message, runner=runner, names=names, port_name=None):
            for done in runner.offer(port_name, *message):
                if not done.repeat:
                    for topic, fields in done.outputs.items():
                        emit(names[topic], done.stamp, fields)

        for port in runner.inputs:
            bus.subscribe(loop.resolved(port.topic, ns).name,
                          lambda m, deliver=deliver, n=port.topic.name: deliver(m, port_name=n))
    commands = [c.name for c in loop.plant_command(plant_p)]
    sync = StampSync(tuple(commands))

    def on_command(message, name):
        for stamp, parts in sync.add(name, *message):
            if parts and not stepper.finished:
                stepper.on_command(stamp, [x for n in commands for x in parts[n]], 0.0)

    for name in commands:
        bus.subscribe(name, lambda m, name=name: on_command(m, name))
    stepper.start(0.0)                      # wall time stands still: no re-send, no watchdog
    bus.drain()
    return {tp: np.array(v) for tp, v in out.items() if tp != CLOCK}
