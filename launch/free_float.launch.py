"""Scenario free_float under `ros2 launch oossim_ros free_float.launch.py [delay_ms:=MS pc_mode:=MODE
duration:=S timing:=lockstep|realtime seed:=N bag_dir:=DIR composed:=true ...]`: the
arguments of oossim.launch.py (beside this file), scenario free_float."""

import importlib.util
from pathlib import Path

_spec = importlib.util.spec_from_file_location('oossim_launch',
                                               Path(__file__).with_name('oossim.launch.py'))
_base = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_base)


def generate_launch_description():
    return _base.generate_launch_description(scenario='free_float')
