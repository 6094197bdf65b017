"""In-process delivery for the composed process, on the model of rclcpp's intra-process
communication (rclpy has none: ros2/rclpy#889).

A volatile topic published in the process is handed from its publisher to the process's
subscribers through a ``LocalBus`` (the bytes as published, with the stamped fields the
publisher encoded, so a reader need not decode them): no DDS subscription is created for
it, and the DDS publish happens only while a subscriber outside the process is matched
(``get_subscription_count()``, checked every ``OUTSIDE_CHECK_S``: a newly matched outside
reader gets the messages from then on), so ``ros2 topic echo``/``hz`` and a separate
recorder still see them. Transient-local (latched) topics stay on DDS, which keeps their
history for late joiners. Subscriptions are decided once every node of the process exists
(``connect``): a topic no node of the process publishes is subscribed over DDS.
"""

from __future__ import annotations

import time
from typing import Any, Callable

from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import serialize_message

from oossim_ros.runner.local_bus import LocalBus

OUTSIDE_CHECK_S = 0.01      # how often a publisher asks DDS for outside subscribers

Handler = Callable[..., None]     # (raw CDR, stamped fields=None)


def _latched(qos: QoSProfile) -> bool:
    return qos.durability == DurabilityPolicy.TRANSIENT_LOCAL


class DdsPublisher:
    """A plain rclpy publisher with the local publisher's ``publish(data, stamped)``."""

    def __init__(self, pub):
        self.pub = pub
        self.topic_name = pub.topic_name

    def publish(self, data, stamped=None) -> None:
        self.pub.publish(data)


class LocalPublisher:
    """Delivers to the process's subscribers, and over DDS while outside ones match."""

    def __init__(self, bus: LocalBus, pub):
        self.bus, self.pub = bus, pub
        self.topic_name = pub.topic_name
        self._outside, self._checked = False, -1.0

    def publish(self, data, stamped=None) -> None:
        raw = data if isinstance(data, (bytes, bytearray)) else serialize_message(data)
        self.bus.publish(self.topic_name, (raw, stamped))
        now = time.monotonic()
        if now - self._checked > OUTSIDE_CHECK_S:
            self._outside, self._checked = self.pub.get_subscription_count() > 0, now
        if self._outside:
            self.pub.publish(raw)


class IntraProcess:
    """The composed process's delivery: publishers and subscriptions of its nodes."""

    def __init__(self):
        self.bus = LocalBus()
        self._local: set[str] = set()               # topics published in the process
        self._waiting: list[tuple] = []             # subscriptions until ``connect``
        self.connected = False

    def publisher(self, node, msg_class, name: str, qos: QoSProfile):
        pub = node.create_publisher(msg_class, name, qos)
        if _latched(qos):
            return DdsPublisher(pub)
        self._local.add(pub.topic_name)
        return LocalPublisher(self.bus, pub)

    def subscription(self, node, msg_class, name: str, handler: Handler,
                     qos: QoSProfile) -> None:
        """``handler(data, stamped)`` for every message of ``name``."""
        sub = (node, msg_class, node.resolve_topic_name(name), handler, qos)
        if self.connected:
            self._subscribe(*sub)
        else:
            self._waiting.append(sub)

    def _subscribe(self, node, msg_class, topic, handler, qos) -> None:
        if topic in self._local and not _latched(qos):
            self.bus.subscribe(topic, lambda m: handler(*m))
        else:
            node.create_subscription(msg_class, topic, handler, qos, raw=True)

    def connect(self) -> None:
        """Every node exists: wire the subscriptions (local where the process publishes)."""
        self.connected = True
        for sub in self._waiting:
            self._subscribe(*sub)
        self._waiting = []

    def is_local(self, topic: str) -> bool:
        return topic in self._local
