"""The transport's floor: how fast can one message hop between two rclpy processes here?

A ``ping`` process publishes a TwistStamped (the loop's QoS, the default executor of the
graph) and a ``pong`` process in its own process answers each with one message; the
ping waits for the answer before sending the next. Nothing else runs. One hop =
half a round trip. The lockstep loop has ``CHAIN_HOPS`` such hops in sequence per step
(robot_plant → ft_sensor → satellite_dynamics → delay_channel → tdpa → robot_plant),
so 1 / (CHAIN_HOPS × hop) bounds its steps per wall second from above, whatever the
nodes compute. ``--in-process`` puts both in one process and executor (the composed
mode's floor).

    python -m oossim_ros.tools.hop_floor [--round-trips N] [--in-process]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np

CHAIN_HOPS = 5
PING, PONG = 'hop_floor/ping', 'hop_floor/pong'


def _pong_node():
    from geometry_msgs.msg import TwistStamped
    from rclpy.node import Node

    from oossim_ros.ros.runtime import LOOP_QOS
    node = Node('hop_floor_pong')
    pub = node.create_publisher(TwistStamped, PONG, LOOP_QOS)
    node.create_subscription(TwistStamped, PING, pub.publish, LOOP_QOS)
    return node


def _ping(round_trips: int, ex, node) -> np.ndarray:
    """Round-trip times (s) of ``round_trips`` ping-pongs, after discovery and warm-up."""
    from geometry_msgs.msg import TwistStamped

    from oossim_ros.ros.runtime import LOOP_QOS
    pub = node.create_publisher(TwistStamped, PING, LOOP_QOS)
    got: list[float] = []
    node.create_subscription(TwistStamped, PONG, lambda _m: got.append(time.perf_counter()),
                             LOOP_QOS)
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() == 0 or node.count_publishers(PONG) == 0:
        ex.spin_once(timeout_sec=0.05)
        if time.monotonic() > deadline:
            raise SystemExit('hop_floor: the pong process was not discovered within 30 s')
    time.sleep(0.5)
    msg = TwistStamped()
    rtts = []
    for i in range(round_trips + 200):           # the first 200: warm-up
        n = len(got)
        t0 = time.perf_counter()
        msg.twist.linear.x = float(i)
        pub.publish(msg)
        while len(got) == n:
            ex.spin_once(timeout_sec=1.0)
            if time.perf_counter() - t0 > 5:
                raise SystemExit('hop_floor: an answer took more than 5 s')
        if i >= 200:
            rtts.append(got[-1] - t0)
    return np.array(rtts)


def measure(round_trips: int = 2000, in_process: bool = False) -> dict[str, float]:
    """{'hop_p50_us', 'hop_p99_us', 'chain_steps_per_s'} (one hop = half a round trip)."""
    import rclpy
    from rclpy.node import Node
    from oossim_ros.ros.runtime import make_executor
    rclpy.init()
    child = None
    try:
        ex = make_executor()
        node = Node('hop_floor_ping')
        ex.add_node(node)
        if in_process:
            ex.add_node(_pong_node())
        else:
            child = subprocess.Popen([sys.executable, '-m', 'oossim_ros.tools.hop_floor',
                                      '--role', 'pong'])
        rtt = _ping(round_trips, ex, node)
    finally:
        if child is not None:
            child.terminate()
            child.wait(timeout=10)
        rclpy.shutdown()
    hop = rtt / 2
    return {'hop_p50_us': float(np.median(hop) * 1e6),
            'hop_p99_us': float(np.percentile(hop, 99) * 1e6),
            'chain_steps_per_s': float(1.0 / (CHAIN_HOPS * np.median(hop)))}


def _serve_pong() -> None:
    import signal

    import rclpy

    from oossim_ros.ros.runtime import make_executor
    rclpy.init()
    ex = make_executor()
    ex.add_node(_pong_node())
    stop: list[int] = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    while not stop:
        ex.spin_once(timeout_sec=0.05)
    rclpy.shutdown()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='hop_floor')
    ap.add_argument('--round-trips', type=int, default=2000)
    ap.add_argument('--in-process', action='store_true')
    ap.add_argument('--role', choices=('ping', 'pong'), default='ping', help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.role == 'pong':
        _serve_pong()
        return 0
    r = measure(a.round_trips, a.in_process)
    where = 'one process' if a.in_process else 'two processes'
    print(f"one hop ({where}): p50 {r['hop_p50_us']:.0f} µs, p99 {r['hop_p99_us']:.0f} µs; "
          f"{CHAIN_HOPS} hops in sequence: at most {r['chain_steps_per_s']:.0f} steps/s")
    return 0


if __name__ == '__main__':
    sys.exit(main())
