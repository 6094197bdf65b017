"""The package's layout: every module imports on its own (no import cycle between
modules, whichever is imported first), and the pure core imports no ROS."""

from __future__ import annotations

import ast
import importlib
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'oossim_ros'
# the pure core: numpy, mujoco, pinocchio, mcap; no rclpy, no message packages
PURE = ('blocks', 'runner', 'wire', 'config', 'analysis', 'display', 'loop.py')
ROS = ('rclpy', 'rosbag2', 'launch', 'launch_ros', 'geometry_msgs', 'sensor_msgs', 'std_msgs',
       'diagnostic_msgs', 'visualization_msgs', 'rosgraph_msgs', 'oossim_interfaces')


def modules(where: Path = PACKAGE) -> list[str]:
    out = []
    for path in sorted(where.rglob('*.py')):
        rel = path.relative_to(ROOT).with_suffix('')
        parts = list(rel.parts)
        if parts[-1] == '__init__':
            parts = parts[:-1]
        out.append('.'.join(parts))
    return out


def imported(path: Path) -> set[str]:
    """Top-level names of the modules a file imports (anywhere in it)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name.split('.')[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.add(node.module.split('.')[0])
    return out


@pytest.mark.parametrize('name', [m for m in modules() if '.ros.' not in m + '.'])
def test_every_module_imports_on_its_own(name):
    """With none of the package loaded, the module imports (a cycle hidden by an import
    order elsewhere fails here). The ROS layer's modules are left to the graph tests:
    importing them loads the middleware."""
    ours = {m: mod for m, mod in sys.modules.items()
            if m == 'oossim_ros' or m.startswith('oossim_ros.')}
    for m in ours:
        del sys.modules[m]
    try:
        importlib.import_module(name)
    finally:                 # the other tests keep the modules they imported
        for m in [m for m in sys.modules if m == 'oossim_ros' or m.startswith('oossim_ros.')]:
            del sys.modules[m]
        sys.modules.update(ours)


def test_the_pure_core_imports_no_ros():
    files = [p for part in PURE for p in ((PACKAGE / part).rglob('*.py')
                                           if (PACKAGE / part).is_dir() else [PACKAGE / part])]
    assert len(files) > 60
    for path in files:
        bad = imported(path) & set(ROS)
        assert not bad, (str(path.relative_to(ROOT)), bad)
