"""Publishers and subscriptions without rclpy's default QoS event handlers.

Works around: rclpy gives each publisher and subscription two event handlers by default
(incompatible QoS, incompatible type). With the EventsExecutor they meet rmw_fastrtps'
AB-BA deadlock between a DataReader's mutex and the rmw event mutex (ros2/rmw_fastrtps#890,
merged upstream, not in the Jazzy rmw_fastrtps 8.4.3 used here); they also cost a wake-up
per graph change.
Delete when: the rmw_fastrtps in use has #890 (and the wake-ups do not matter).
"""

from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks


class NoDefaultEventHandlers:
    """Node mixin (before ``rclpy.node.Node`` in the bases): ``create_publisher`` and
    ``create_subscription`` without default event handlers unless ``event_callbacks``
    is given."""

    def create_publisher(self, *args, **kwargs):
        kwargs.setdefault('event_callbacks', PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, *args, **kwargs):
        kwargs.setdefault('event_callbacks',
                          SubscriptionEventCallbacks(use_default_callbacks=False))
        return super().create_subscription(*args, **kwargs)
