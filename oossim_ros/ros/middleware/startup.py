"""Start-up gating: the plant takes step 0 only once the graph's endpoints are matched.

Works around: discovery is asynchronous and a volatile reliable writer delivers nothing
to a reader it has not matched yet (ros2/demos#160), so the loop's or the bag's first
steps would be lost. The graph queries (``get_node_names``, ``count_subscribers``) come
from the graph cache, not from a writer's matching; a matched count exists only per
endpoint (ros2/rmw#120) and one process cannot ask it of another's reader. So:
- ``MatchedReport`` (recorder): publishes ``recorder/matched``, its subscriptions'
  matched publishers per topic, whenever they change;
- ``StartupGate`` (robot_plant): ready once the nodes it waits for are discovered, every
  loop topic has its writer and readers, and the recorder has matched every writer it
  could; the plant then lets endpoint matching settle for ``SETTLE_S``.
Delete when: not as a whole while the loop starts unsynchronised (asynchronous discovery
is by design). ``MatchedReport`` polling could give way to matched events on the
recorder's subscriptions once ros2/rmw_fastrtps#890 is in (see ``qos_events``).
"""

from __future__ import annotations

from typing import Mapping

import yaml
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from std_msgs.msg import String

from oossim_ros.wire import topics

SETTLE_S = 0.3             # ready this long before step 0: endpoint matching settles
MATCHED_PERIOD_S = 0.02    # how often the recorder checks its matched publishers


class MatchedReport:
    """The recorder's side: ``subs`` (relative topic name -> subscription), checked
    every ``MATCHED_PERIOD_S``, published on ``recorder/matched`` when changed."""

    def __init__(self, node, subs: Mapping[str, object], qos):
        self._subs = subs
        self._pub = node.create_publisher(String, topics.RECORDER_MATCHED.name, qos)
        self._matched: dict[str, int] | None = None
        node.create_timer(MATCHED_PERIOD_S, self.report)

    def report(self) -> None:
        """Publish the matched publishers per topic when they change."""
        matched = {name: sub.get_publisher_count() for name, sub in self._subs.items()}
        if matched != self._matched:
            self._matched = matched
            self._pub.publish(String(data=yaml.safe_dump(matched)))


class StartupGate:
    """The plant's side. ``wait_for``: node names; ``known``: topic name -> Topic (what
    the recorder may report); ``consumers``: loop topic -> its subscribers besides the
    recorder."""

    def __init__(self, node, wait_for: list[str], known: Mapping[str, topics.Topic],
                 consumers: Mapping[topics.Topic, int], qos):
        self.node, self.wait_for, self.known, self.consumers = node, wait_for, known, consumers
        self.recorder_matched: dict[str, int] | None = None
        node.create_subscription(String, topics.RECORDER_MATCHED.name,
                                 self._on_recorder_matched, qos)

    def ready(self) -> bool:
        node = self.node
        names = set(node.get_node_names())
        if any(n not in names for n in self.wait_for):
            return False
        if not self.wait_for:
            return True
        if not all(node.count_publishers(t.name) > 0 and node.count_subscribers(t.name) >= n
                   for t, n in self.consumers.items()):
            return False
        if 'recorder' not in self.wait_for:
            return True
        # the recorder takes no part in lockstep: a writer it has not matched yet would
        # leave the first steps out of the bag
        return self.recorder_matched is not None and not self.recorder_unmatched()

    def recorder_unmatched(self) -> list[str]:
        """Topics with a writer the recorder could match (its type; reliable; and
        transient_local for a latched topic) that it has not matched yet."""
        out = []
        for name, n in (self.recorder_matched or {}).items():
            topic = self.known.get(name)
            if topic is None:
                continue
            matchable = sum(i.topic_type == topic.type
                            and i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                            and (not topic.latched or i.qos_profile.durability ==
                                 DurabilityPolicy.TRANSIENT_LOCAL)
                            for i in self.node.get_publishers_info_by_topic(name))
            if n < matchable:
                out.append(name)
        return sorted(out)

    def _on_recorder_matched(self, msg: String):
        self.recorder_matched = yaml.safe_load(msg.data) or {}

    def waiting_for(self) -> str:
        missing = sorted(set(self.wait_for) - set(self.node.get_node_names()))
        if missing:
            return f"nodes {', '.join(missing)}"
        if self.recorder_matched is None and 'recorder' in self.wait_for:
            return 'the recorder'
        return f"the recorder to match {', '.join(self.recorder_unmatched()) or 'the loop'}"
