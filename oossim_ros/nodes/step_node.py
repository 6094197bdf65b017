"""Base of the loop's processing nodes: inputs matched by exact stamp, one output set
per step, invalid inputs rejected and counted, duplicates answered from cache."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from .. import topics
from ..stamp_sync import StampSync
from . import messages
from .runtime import OossimNode, qos_for


class StepNode(OossimNode):
    """Subclasses call ``add_input`` for each input and implement ``compute``."""

    def __init__(self, name: str):
        super().__init__(name)
        self._inputs: list[str] = []
        self._sync: StampSync | None = None
        self._cached: list[tuple[Any, Any]] = []

    def add_input(self, topic: topics.Topic, msg_type, frame: str,
                  convert: Callable[[Any], Any]) -> None:
        slot = topic.name
        self._inputs.append(slot)
        self._sync = StampSync(tuple(self._inputs))

        def on_message(msg, slot=slot):
            if msg.header.frame_id != frame:
                self.count(f'rejected_frame:{slot}')
                return
            value = convert(msg)
            if not all(messages.valid(np.asarray(v, float)) for v in
                       (value if isinstance(value, tuple) else (value,))):
                self.count(f'rejected_invalid:{slot}')
                return
            ns = messages.stamp_ns(msg)
            for stamp, values in self._sync.add(slot, ns, value):
                if not values:          # repeat of the last step: re-send its result
                    self.count('duplicates')
                    self._send(self._cached)
                    continue
                self._cached = self.compute(stamp, values)
                self._send(self._cached)
                self.maybe_publish_diagnostics(stamp)

        self.create_subscription(msg_type, topic.name, on_message, qos_for(topic))

    def output(self, topic: topics.Topic, msg_type):
        return self.create_publisher(msg_type, topic.name, qos_for(topic))

    @staticmethod
    def _send(outputs) -> None:
        for pub, msg in outputs:
            pub.publish(msg)

    def compute(self, stamp_ns: int, values: dict[str, Any]) -> list[tuple[Any, Any]]:
        raise NotImplementedError

    def on_shutdown(self) -> None:
        if self._sync is not None:
            self.counters['stale_inputs'] = self._sync.stale
            if self._sync.last_stamp is not None:
                self.maybe_publish_diagnostics(self._sync.last_stamp, force=True)
