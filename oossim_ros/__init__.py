"""oossim_ros: a ROS 2 node graph simulating the DLR OOS-SIM on-orbit-servicing facility."""

import os as _os
import re as _re
from importlib import metadata as _metadata
from pathlib import Path as _Path

# The package renders nothing with MuJoCo: without this, importing mujoco loads its GL
# context, whose glfw probe starts a Python subprocess (~0.3 s per process).
_os.environ.setdefault('MUJOCO_GL', 'disable')


def _version() -> str:
    """The installed distribution's version (setup.py takes it from package.xml), else
    package.xml's beside the source tree."""
    try:
        return _metadata.version('oossim_ros')
    except _metadata.PackageNotFoundError:
        xml = _Path(__file__).resolve().parents[1] / 'package.xml'
        found = _re.search(r'<version>([^<]+)</version>', xml.read_text()) if xml.is_file() \
            else None
        return found.group(1) if found else 'unknown'


__version__ = _version()
