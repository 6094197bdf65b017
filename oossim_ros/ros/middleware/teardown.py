"""Release the middleware after the work is done, in a bounded time.

Works around two hangs at exit (no upstream issue found for either; the first is of the
GIL-versus-rmw-lock kind of ros2/rclpy#1722):
- rcl_node_fini (Fast DDS participant deletion) can deadlock inside C++ with the GIL held
  (rarely, under load, either executor): past ``TEARDOWN_TIMEOUT_S`` a libc timer
  (``exit_timer``) ends the process with the run's status; the stacks go to stderr half
  a second before ("Timeout (0:00:02.5)!");
- nodes left to the interpreter's finalizers while the executor still held them could
  deadlock in an event handler's ``__exit__``: the executor lets go of them first.
Delete when: with rclpy/rmw_fastrtps updates, parallel runs under load never print the
"Timeout" stacks, and still exit cleanly with the nodes left to the finalizers.
"""

from __future__ import annotations

import faulthandler

from oossim_ros.ros.middleware.exit_timer import arm_exit

TEARDOWN_TIMEOUT_S = 3.0


def release(ex, nodes, code: int) -> None:
    """Arm the bounded exit (for the rest of the process, finalizers included; never
    cancelled: nothing after this may block), then take ``nodes`` off the executor ``ex``,
    shut it down and destroy the nodes in reverse order."""
    arm_exit(TEARDOWN_TIMEOUT_S, code)
    faulthandler.dump_traceback_later(TEARDOWN_TIMEOUT_S - 0.5)
    for node in nodes:
        ex.remove_node(node)
    ex.shutdown()
    for node in reversed(nodes):
        node.destroy_node()
