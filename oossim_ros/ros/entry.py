"""The console scripts: the venv's libraries are made loadable (``middleware.venv_libs``,
a re-exec) before rclpy is imported, then the node's ``main`` runs."""

from __future__ import annotations

import importlib

from oossim_ros.ros.middleware import venv_libs


def _main(module: str):
    def main() -> None:
        venv_libs.ensure()
        importlib.import_module(f'oossim_ros.ros.{module}').main()
    main.__name__ = module
    return main


ft_sensor = _main('ft_sensor')
satellite_dynamics = _main('satellite_dynamics')
delay_channel = _main('delay_channel')
tdpa = _main('tdpa')
robot_plant = _main('robot_plant')
recorder = _main('recorder')
servicer_arm = _main('servicer_arm')
composed = _main('composed')
