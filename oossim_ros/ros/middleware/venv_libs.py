"""The node's own venv libraries on LD_LIBRARY_PATH when another venv's ``ros2 run`` starts it.

The wheels' ``ros_wheels_bootstrapper`` (a .pth) re-executes each interpreter once with its
venv's ``lib/`` and ``ros_*.libs`` on LD_LIBRARY_PATH, guarded by the environment variable
``_ROS_WHEELS_BOOTSTRAP_COMPLETE``. A ``ros2`` CLI installed in another venv has set that
guard in the environment its child inherits, so the node's interpreter skips its own
bootstrap: this venv's ``lib/`` (``oossim_interfaces``' type support, found by name at
publisher creation) is missing and the node fails with "Could not load library
liboossim_interfaces__rosidl_typesupport_fastrtps_c.so". ``ensure`` re-executes once with
them first. Delete when the bootstrapper's guard names the venv it completed for.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

GUARD = '_OOSSIM_VENV_LIBS'


def missing() -> list[str]:
    """This venv's library directories not on LD_LIBRARY_PATH."""
    site = Path(sys.prefix, 'lib', f'python{sys.version_info.major}.{sys.version_info.minor}',
                'site-packages')
    dirs = [os.path.join(sys.prefix, 'lib')] + sorted(str(p) for p in site.glob('ros_*.libs'))
    have = set(os.environ.get('LD_LIBRARY_PATH', '').split(os.pathsep))
    return [d for d in dirs if d not in have]


def ensure() -> None:
    """Re-execute this process with the missing directories first (once)."""
    if sys.prefix == sys.base_prefix or os.environ.get(GUARD):
        return
    add = missing()
    if not add:
        return
    old = os.environ.get('LD_LIBRARY_PATH', '')
    env = dict(os.environ, LD_LIBRARY_PATH=os.pathsep.join(add + ([old] if old else [])))
    env[GUARD] = '1'
    os.execve(sys.executable, sys.orig_argv, env)
