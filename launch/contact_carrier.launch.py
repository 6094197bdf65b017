"""Scenario contact_carrier under `ros2 launch oossim_ros contact_carrier.launch.py [delay_ms:=MS pc_mode:=MODE
duration:=S timing:=lockstep|realtime seed:=N bag_dir:=DIR composed:=true ...]`: the
arguments of oossim.launch.py (beside this file), scenario contact_carrier."""

import importlib.util
from pathlib import Path

_spec = importlib.util.spec_from_file_location('oossim_launch',
                                               Path(__file__).with_name('oossim.launch.py'))
_base = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_base)


def generate_launch_description():
    return _base.generate_launch_description(scenario='contact_carrier')
