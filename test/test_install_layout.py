"""The package is where `ros2 run oossim_ros <node>` looks for it (ament prefix layout)."""

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from oossim_ros import loop
from oossim_ros.tools import prepare_run

ROOT = Path(__file__).resolve().parents[1]
# every block of the loop table and the recorder: setup.py, venv.sh and run_sim.sh list them
NODES = [b.node for b in loop.BLOCKS + loop.SERVICER_BLOCKS] + ['recorder']


def ros2_run_lookup(package: str, executable: str) -> Path:
    """What ros2cli does: the package's prefix from the ament index, then lib/<pkg>/<exe>."""
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if (Path(prefix) / 'share/ament_index/resource_index/packages' / package).is_file():
            exe = Path(prefix) / 'lib' / package / executable
            if exe.is_file() and os.access(exe, os.X_OK):
                return exe
            raise FileNotFoundError(exe)
    raise LookupError(package)


@pytest.mark.parametrize('node', NODES + ['analyze'])
def test_ros2_run_finds_every_node(node):
    assert ros2_run_lookup('oossim_ros', node).name == node


def test_colcon_layout_files():
    assert (ROOT / 'resource/oossim_ros').is_file()
    cfg = (ROOT / 'setup.cfg').read_text()
    assert 'script_dir=$base/lib/oossim_ros' in cfg and 'install_scripts=$base/lib/oossim_ros' in cfg
    pkg = ET.parse(ROOT / 'package.xml').getroot()
    assert pkg.findtext('name') == 'oossim_ros'
    assert pkg.find('export/build_type').text == 'ament_python'
    deps = {e.text for e in pkg.findall('exec_depend')}
    for needed in ('rclpy', 'geometry_msgs', 'sensor_msgs', 'std_msgs', 'rosgraph_msgs',
                   'diagnostic_msgs', 'oossim_interfaces'):
        assert needed in deps
    setup = (ROOT / 'setup.py').read_text()
    for node in NODES:
        assert f"'{node}'" in setup


def test_the_scripts_start_and_install_every_node_of_the_loop_table():
    venv = next(line for line in (ROOT / 'scripts/venv.sh').read_text().splitlines()
                if line.strip().startswith('for exe in'))
    assert 'nodes_first=("${graph_nodes[@]}")' in (ROOT / 'scripts/run_sim.sh').read_text()
    for node in NODES + [b.node for b in loop.SERVICER_BLOCKS]:
        assert f' {node} ' in venv + ' ', node
    for servicer in (False, True):       # run_sim starts what prepare_run lists: the table's
        params = {loop.PLANT: {'servicer': servicer}}
        started = prepare_run.graph_nodes(params)
        assert sorted(started + [loop.PLANT]) == sorted(
            ['recorder'] + [key for key, _, _ in loop.graph(servicer)])
