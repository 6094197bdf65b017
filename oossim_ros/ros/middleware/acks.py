"""Wait at exit until every reliable subscriber acknowledged what the nodes published.

Works around: destroying a publisher drops the samples a reader has not acknowledged yet
(no linger in rcl/Fast DDS), so the recorder would lose the last steps and the final
diagnostics; ``wait_for_all_acked`` is the way to wait (the API ros2/rmw#295 asked for). A sample
a reader missed is re-sent after the writer's next heartbeat: 50 ms with the package's
profile (``fastdds_profile``), 3 s without. Normally all is acknowledged within ~0.06 s.
Delete when: publisher destruction waits for acknowledgements (not so in Jazzy).
"""

from __future__ import annotations

import sys
import time

from rclpy.duration import Duration

ACK_TIMEOUT_S = 2.0


def wait_acked(nodes, seconds: float = ACK_TIMEOUT_S) -> None:
    """Until every reliable subscriber acknowledged what ``nodes`` published (their last
    samples and final diagnostics must reach the recorder before this process exits), at
    most ``seconds``; a warning if some were not."""
    end = time.monotonic() + seconds
    for node in nodes:
        for pub in node.publishers:
            left = end - time.monotonic()
            if left <= 0 or not pub.wait_for_all_acked(Duration(seconds=left)):
                print(f'[{nodes[-1].get_name()}] warning: {pub.topic_name} not acknowledged '
                      f'by every subscriber within {seconds:g} s; the bag may lack its last '
                      'samples', file=sys.stderr, flush=True)
                return
