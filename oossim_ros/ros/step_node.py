"""Base of the loop's processing nodes: inputs matched by exact stamp, one output set
per step, invalid inputs rejected and counted, duplicates answered from cache."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from oossim_ros import loop
from oossim_ros.wire import cdr, topics
from oossim_ros.wire.stamp_sync import REMEMBERED, StampSync
from oossim_ros.ros import messages
from oossim_ros.ros.runtime import OossimNode, writer_qos

Outputs = list[tuple[Any, Any]]   # (publisher, message) pairs of one step


@dataclass
class _Group:
    """Inputs computed together: ``compute(stamp, {topic: value})`` -> outputs."""
    compute: Callable[[int, dict[str, Any]], Outputs]
    slots: list[str] = field(default_factory=list)
    sync: StampSync | None = None
    cache: dict[int, Outputs] = field(default_factory=dict)   # recent steps' outputs


class StepNode(OossimNode):
    """A block of ``loop.BLOCKS`` around its pure step object ``logic``: ``step(k, inputs)``
    for the group 'step', ``step_<group>`` for any other input group; inputs by topic
    name, outputs {topic: fields in LAYOUTS order}. ``wire()`` creates the ports."""

    def __init__(self, name: str):
        super().__init__(name)
        self.block = name
        self.logic: Any = None
        self._groups: dict[str, _Group] = {}
        self.pubs: dict[topics.Topic, Any] = {}
        self._frames: dict[topics.Topic, str] = {}

    def wire(self, side: dict[topics.Topic, Callable[[bytes], None]] | None = None) -> None:
        """Publishers of the block's output ports and stamp-matched subscriptions of its
        step inputs, as ``loop.BLOCKS`` has them for this node's parameters; ``side``:
        the raw-message handler of each input outside the step groups."""
        for port in loop.outputs(self.block, self.p):
            self.pubs[port.topic] = self.output(port.topic)
            self._frames[port.topic] = port.frame
        for port in loop.inputs(self.block, self.p):
            if port.group:
                self.add_input(port)
            else:
                self.create_subscription(messages.message_class(port.topic.type),
                                         port.topic.name, (side or {})[port.topic],
                                         self.input_qos(port.topic), raw=True)

    def add_input(self, port: loop.Port) -> None:
        """Subscribe (raw CDR) to the port's stamped topic; its float64 fields (a pose's
        attitude for ``value='attitude'``) go to the group's compute."""
        g = self._groups.get(port.group)
        if g is None:
            step = getattr(self.logic, 'step' if port.group == 'step' else f'step_{port.group}')
            g = self._groups[port.group] = _Group(
                lambda stamp, values: self.encode(stamp, step(stamp // self.period_ns, values)))
        topic, frame = port.topic, port.frame
        convert = messages.pose_quaternion if port.value == 'attitude' else None
        slot = topic.name
        period_ns = self.period_ns
        g.slots.append(slot)
        g.sync = StampSync(tuple(g.slots))

        def on_message(data: bytes, slot=slot, g=g, main=port.group == 'step'):
            try:
                msg = messages.read(data, topic.type)
            except cdr.CdrError:
                self.count(f'rejected_malformed:{slot}')
                return
            if msg.frame_id != frame:
                self.count(f'rejected_frame:{slot}')
                return
            if not messages.valid(msg.values):
                self.count(f'rejected_invalid:{slot}')
                return
            if msg.stamp_ns % period_ns:   # not a step of this node's T: another graph's T
                self.count(f'rejected_stamp:{slot}')
                return
            value = msg.values if convert is None else convert(msg.values)
            done = g.sync.add(slot, msg.stamp_ns, value)
            self.counters['stale_inputs'] = sum(x.sync.stale for x in self._groups.values())
            for stamp, values in done:
                if values:
                    if self.pending_live:
                        self.take_pending(stamp // period_ns)
                    if not self.working:
                        self.working = True
                        self.get_logger().info(f'first step (stamp {stamp * 1e-9:g} s)')
                    out = g.cache[stamp] = g.compute(stamp, values)
                    if len(g.cache) > REMEMBERED:
                        del g.cache[next(iter(g.cache))]
                    if main:   # counters snapshot on the main group's steps only (the
                        #           others run ahead of it by a race-dependent amount)
                        self.maybe_publish_diagnostics(stamp)
                else:                   # the step was re-sent: answer it from cache, once
                    self.count('duplicates')
                    out = g.cache.get(stamp, ())
                for pub, msg in out:
                    pub.publish(msg)

        self.create_subscription(messages.message_class(topic.type), topic.name, on_message,
                                 self.input_qos(topic), raw=True)

    def output(self, topic: topics.Topic):
        return self.create_publisher(messages.message_class(topic.type), topic.name,
                                     writer_qos(topic))

    def encode(self, stamp_ns: int, out: dict[topics.Topic, Any]) -> Outputs:
        """The step's outputs as (publisher, CDR message) pairs."""
        return [(self.pubs[topic], cdr.encode_stamped(stamp_ns, self._frames[topic],
                                                      topics.floats(fields)))
                for topic, fields in out.items()]

    def on_shutdown(self) -> None:
        last = [g.sync.last_stamp for g in self._groups.values() if g.sync.last_stamp is not None]
        if last:
            self.maybe_publish_diagnostics(max(last), force=True)
            rejected = sum(v for k, v in self.counters.items() if k.startswith('rejected'))
            self.get_logger().info(f'stopped after stamp {max(last) * 1e-9:g} s '
                                   f'({rejected} inputs rejected)')
        else:
            self.get_logger().info('stopped before any step (its inputs never came)')

    def log_ready(self) -> None:
        inputs = sorted(s for g in self._groups.values() for s in g.slots)
        self.get_logger().info(f"ready; waiting for {', '.join(inputs)}")
