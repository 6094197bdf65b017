"""Base of the loop's processing nodes: a block of ``loop.BLOCKS`` around its pure step
object, stepped by a ``runner.BlockRunner`` (inputs matched by exact stamp, one output set
per step, re-sent steps answered from cache); invalid inputs rejected and counted."""

from __future__ import annotations

from typing import Any, Callable

from oossim_ros.runner.block_runner import BlockRunner
from oossim_ros.wire import cdr, topics
from oossim_ros.ros import messages
from oossim_ros.ros.runtime import OossimNode, writer_qos


class StepNode(OossimNode):
    """``logic_factory(params)`` builds the block's step object from the node's validated
    parameters; the ports (publishers of the outputs, stamp-matched subscriptions of the
    step inputs) are made here. A port outside the step groups (``group=''``) goes to the
    subclass's ``on_side_input(topic, values)``."""

    def __init__(self, name: str, logic_factory: Callable[[dict], Any], argv=None, intra=None,
                 namespace: str | None = None):
        super().__init__(name, argv, intra, namespace)
        self.block = name
        self.logic = logic_factory(self.p)
        self.runner = BlockRunner(name, self.p, self.logic, self.period_ns)
        self.runner.before_step = self._before_step
        self.pubs = {port.topic: self.publisher(messages.message_class(port.topic.type),
                                                port.topic.name, writer_qos(port.topic))
                     for port in self.runner.outputs}
        self._frames = {port.topic: port.frame for port in self.runner.outputs}
        for port in self.runner.inputs:
            self._subscribe(port.topic, port.frame, self.runner.offer)
        for port in self.runner.side_inputs:
            self._subscribe(port.topic, port.frame,
                            lambda name, stamp, values, topic=port.topic:
                            self.on_side_input(topic, values))

    def _subscribe(self, topic: topics.Topic, frame: str, offer) -> None:
        """A raw subscription of a stamped input: checked, then ``offer(name, stamp,
        values)``."""
        slot, type_name, period_ns = topic.name, topic.type, self.period_ns
        n_fields = len(topics.LAYOUTS[type_name])

        def on_message(data: bytes, stamped: cdr.Stamped | None = None) -> None:
            if stamped is None:
                try:
                    stamped = cdr.decode_stamped(data, n_fields)
                except cdr.CdrError:
                    self.count(f'rejected_malformed:{slot}')
                    return
            if stamped.frame_id != frame:
                self.count(f'rejected_frame:{slot}')
                return
            if not messages.valid(stamped.values):
                self.count(f'rejected_invalid:{slot}')
                return
            if stamped.stamp_ns % period_ns:   # not a step of this node's T: another graph's
                self.count(f'rejected_stamp:{slot}')
                return
            for done in offer(slot, stamped.stamp_ns, stamped.values) or ():
                self._publish(done)

        self.raw_subscription(messages.message_class(type_name), slot, on_message,
                              self.input_qos(topic))

    def on_side_input(self, topic: topics.Topic, values) -> None:
        """A checked message of a port outside the step groups (override)."""

    def _before_step(self, stamp: int) -> None:
        if self.pending_live:
            self.take_pending(stamp // self.period_ns)
        if not self.working:
            self.working = True
            self.get_logger().info(f'first step (stamp {stamp * 1e-9:g} s)')

    def _publish(self, done) -> None:
        stamp = done.stamp
        for topic, fields in done.outputs.items():
            values = tuple(fields)
            frame = self._frames[topic]
            self.pubs[topic].publish(cdr.encode_stamped(stamp, frame, values),
                                     cdr.Stamped(stamp, frame, values))
        if done.main and not done.repeat:   # counters snapshot on the main group's steps
            self.maybe_publish_diagnostics(stamp)   # (the others run ahead by a race)

    def refresh_counters(self) -> None:
        self.counters.update(self.runner.counters())

    def on_shutdown(self) -> None:
        last = self.runner.last_stamp
        if last is not None:
            self.maybe_publish_diagnostics(last, force=True)
            rejected = sum(v for k, v in self.counters.items() if k.startswith('rejected'))
            self.get_logger().info(f'stopped after stamp {last * 1e-9:g} s '
                                   f'({rejected} inputs rejected)')
        else:
            self.get_logger().info('stopped before any step (its inputs never came)')

    def log_ready(self) -> None:
        inputs = sorted(p.topic.name for p in self.runner.inputs)
        self.get_logger().info(f"ready; waiting for {', '.join(inputs)}")
