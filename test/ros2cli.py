"""The real ROS 2 Jazzy command line for tests: ../shared/tools/ros2cli-jazzy (or
OOSSIM_ROS2CLI) installed once into a venv of its own, .venv-ros2cli (its own rclpy from
the same pins), so the project's venv never has a `ros2` on PATH by accident."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE = Path(os.environ.get('OOSSIM_ROS2CLI', ROOT.parent / 'shared/tools/ros2cli-jazzy'))
VENV = ROOT / '.venv-ros2cli'


def ensure() -> Path | None:
    """The CLI venv's bin directory, set up on first use; None if the CLI sources are not
    here (the caller skips, naming SOURCE)."""
    if not (SOURCE / 'install.sh').is_file():
        return None
    marker = VENV / '.installed'
    with open(str(VENV) + '.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not marker.exists():
            pins = [ln for ln in (ROOT / 'requirements.txt').read_text().splitlines()
                    if ln.startswith('ros-jazzy-')]
            for cmd in ([sys.executable, '-m', 'venv', '--clear', str(VENV)],
                        [str(VENV / 'bin/python'), '-m', 'pip', 'install', '-q',
                         '--disable-pip-version-check', *pins, '-c',
                         str(ROOT / 'constraints.txt')],
                        ['bash', str(SOURCE / 'install.sh'), str(VENV)]):
                r = subprocess.run(cmd, capture_output=True, text=True)
                if r.returncode:
                    raise RuntimeError(f'setting up the ros2 CLI: {cmd} failed:\n'
                                       f'{r.stderr[-3000:]}')
            marker.touch()
    return VENV / 'bin'


def env_with_cli(base: dict[str, str], bin_dir: Path) -> dict[str, str]:
    """``base`` with the CLI's `ros2` on PATH and the project's venv (the package's
    prefix) on AMENT_PREFIX_PATH, as a user who sourced both would have."""
    env = dict(base)
    # a user's shell: no library path or bootstrap guard of the test's interpreter (the
    # node must find its venv's libraries under the CLI's environment: middleware/venv_libs)
    for name in ('LD_LIBRARY_PATH', '_ROS_WHEELS_BOOTSTRAP_COMPLETE', '_OOSSIM_VENV_LIBS'):
        env.pop(name, None)
    env['PATH'] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    prefixes = [str(Path(sys.prefix)), str(VENV)]
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(prefixes)
    env.pop('PYTHONPATH', None)
    return env
