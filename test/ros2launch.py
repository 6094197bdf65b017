"""The real ROS 2 Jazzy launch system for tests: ../shared/tools/ros2launch-jazzy (or
OOSSIM_ROS2LAUNCH) installed once into the CLI's venv (``ros2cli.VENV``, after the CLI),
with the build packages its composition_interfaces needs (the project's pins)."""

from __future__ import annotations

import fcntl
import os
import subprocess
from pathlib import Path

import ros2cli

SOURCE = Path(os.environ.get('OOSSIM_ROS2LAUNCH',
                             ros2cli.ROOT.parent / 'shared/tools/ros2launch-jazzy'))
BUILD_PINS = ('catkin_pkg', 'empy', 'lark-parser')     # rosidl's CMake needs them


def ensure() -> Path | None:
    """The CLI venv's bin directory with `ros2 launch`; None if the sources are not here."""
    if not (SOURCE / 'install.sh').is_file() or ros2cli.ensure() is None:
        return None
    venv = ros2cli.VENV
    marker = venv / '.launch-installed'
    with open(str(venv) + '.launch.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not marker.exists():
            pins = [ln for ln in (ros2cli.ROOT / 'requirements.txt').read_text().splitlines()
                    if ln.split('==')[0] in BUILD_PINS]
            for cmd in ([str(venv / 'bin/python'), '-m', 'pip', 'install', '-q',
                         '--disable-pip-version-check', *pins, '-c',
                         str(ros2cli.ROOT / 'constraints.txt')],
                        ['bash', str(SOURCE / 'install.sh'), str(venv)]):
                r = subprocess.run(cmd, capture_output=True, text=True)
                if r.returncode:
                    raise RuntimeError(f'setting up ros2 launch: {cmd} failed:\n'
                                       f'{r.stderr[-3000:]}')
            marker.touch()
    return venv / 'bin'
