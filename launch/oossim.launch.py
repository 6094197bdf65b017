"""The oossim_ros graph under `ros2 launch`, with run_sim.sh's choices as launch arguments.

    ros2 launch oossim_ros oossim.launch.py scenario:=contact delay_ms:=20
    ros2 launch oossim_ros contact.launch.py delay_ms:=20 pc_mode:=off duration:=2

The scenario's parameter file (share/oossim_ros/config/SCENARIO.yaml) is composed with the
arguments given exactly as scripts/run_sim.sh composes it (oossim_ros.tools.prepare_run:
validated first; a bad value stops the launch naming it) into one ros__parameters file
that every node reads; then the recorder, the loop's nodes (the capture's servicer side
under /servicer) and robot_plant start as `launch_ros` Nodes, and when robot_plant ends
(the scenario's duration) the launch shuts down: SIGINT to the others, the recorder closes
its bag. Same scenario, arguments and seed: the same bag data as run_sim.sh's.
An argument left '' keeps the scenario's value.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import time
from pathlib import Path

from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, LogInfo, OpaqueFunction,
                            RegisterEventHandler)
from launch.event_handlers import OnProcessExit, OnShutdown
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# launch argument -> run_sim.sh / prepare_run flag ('' : not given)
FLAGS = {'duration': '--duration', 'delay_ms': '--delay-ms', 'pc_mode': '--pc',
         'integrator': '--integrator', 'delay_variation_ms': '--delay-variation-ms',
         'jitter_ms': '--jitter-ms', 'loss': '--loss',
         'measurement_delay_ms': '--measurement-delay-ms', 'timing': '--timing',
         'rate': '--rate', 'seed': '--seed', 'namespace': '--namespace'}
ARGUMENTS = {
    'scenario': ('contact', 'scenario: contact, free_float, sdr, contact_carrier, capture'),
    'bag_dir': ('', 'bag directory to create (default: runs/SCENARIO-UTC time)'),
    'composed': ('false', 'true: all nodes in one process (the one-robot graph only)'),
    'set': ('', 'node.param=value overrides, separated by spaces (run_sim --set)'),
    'duration': ('', 'simulated duration, s'), 'delay_ms': ('', 'command-path delay, ms'),
    'pc_mode': ('', 'passivity controller: off | standard | optimal'),
    'integrator': ('', 'satellite integrator: euler | passive | reference'),
    'delay_variation_ms': ('', 'delay variation, ms'), 'jitter_ms': ('', 'jitter, ms'),
    'loss': ('', 'loss probability'), 'measurement_delay_ms': ('', 'measurement delay, ms'),
    'timing': ('', 'lockstep | realtime'), 'rate': ('', 'control rate, Hz (T = 1/rate)'),
    'seed': ('', 'seed of the random generators'),
    'namespace': ('', 'namespace of the whole graph'),
}


def _package() -> tuple[Path, Path]:
    """The package's share directory and its executables' directory (prepare_run and
    shm_clean run with the package's own interpreter: `ros2 launch` may run under
    another Python)."""
    from ament_index_python.packages import get_package_prefix, get_package_share_directory
    return (Path(get_package_share_directory('oossim_ros')),
            Path(get_package_prefix('oossim_ros')) / 'lib' / 'oossim_ros')


def _graph(context, *args, **kwargs):
    get = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    scenario = get['scenario']
    bag = get['bag_dir'] or str(Path('runs') / f"{scenario}-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}")
    bag = os.path.abspath(os.path.expanduser(bag))
    if os.path.exists(bag):
        raise RuntimeError(f'bag_dir {bag} already exists')
    work = Path(tempfile.mkdtemp(prefix='oossim-launch.'))
    params, nodes_file = work / 'run_parameters.yaml', work / 'nodes'
    share, lib = _package()
    started = time.time() - 1              # shared-memory files from here on are this run's
    argv = ['--config-dir', str(share / 'config'), '--scenario', scenario, '--bag-dir', bag,
            '--output', str(params), '--nodes-file', str(nodes_file)]
    for name, flag in FLAGS.items():
        if get[name]:
            argv += [flag, get[name]]
    for item in get['set'].split():
        argv += ['--set', item]
    r = subprocess.run([str(lib / 'prepare_run'), *argv], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f'oossim_ros: {r.stderr.strip() or "prepare_run failed"}')
    Path(bag).parent.mkdir(parents=True, exist_ok=True)
    graph_ns = get['namespace'].strip('/')
    composed = get['composed'].lower() in ('1', 'true', 'yes', 'on')
    sections = nodes_file.read_text().split()      # recorder, then the loop's (servicer/...)
    if composed and any('/' in s for s in sections):
        raise RuntimeError(f"composed:=true runs the one-robot graph only, not scenario "
                           f"{scenario}'s servicer side")

    def node(section: str) -> Node:
        exe = section.rsplit('/', 1)[-1]
        ns = '/'.join(x for x in (graph_ns, section.rpartition('/')[0]) if x)
        return Node(package='oossim_ros', executable=exe, namespace=ns or None,
                    parameters=[params], output='screen', emulate_tty=False,
                    sigterm_timeout='10', sigkill_timeout='5')

    main = node('composed') if composed else node('robot_plant')
    others = [] if composed else [node(s) for s in sections]
    running = {id(x) for x in [main, *others]}

    def ended(event, _context):
        """Once every node has ended: Fast DDS's shared-memory files a node's exit timer
        left (ros/middleware/shm_clean.py; run_sim.sh does the same after its run)."""
        running.discard(id(event.action))
        if not running:
            subprocess.run([str(lib / 'shm_clean'), '--since', str(started)])
    return [
        LogInfo(msg=f'oossim_ros: scenario {scenario}, bag {bag}'),
        *others, main,
        # the run ends with the plant (its duration): stop the rest, the recorder last
        RegisterEventHandler(OnProcessExit(target_action=main, on_exit=[
            LogInfo(msg=f'oossim_ros: {"composed" if composed else "robot_plant"} finished; '
                        f'bag {bag}'),
            EmitEvent(event=Shutdown(reason='robot_plant finished'))])),
        RegisterEventHandler(OnProcessExit(on_exit=ended)),
        RegisterEventHandler(OnShutdown(on_shutdown=[OpaqueFunction(
            function=lambda _ctx: _remove(work))])),
    ]


def _remove(work: Path) -> None:
    for f in work.iterdir():
        f.unlink()
    work.rmdir()


def generate_launch_description(scenario: str | None = None) -> LaunchDescription:
    args = []
    for name, (default, description) in ARGUMENTS.items():
        if name == 'scenario' and scenario is not None:
            default = scenario
        args.append(DeclareLaunchArgument(name, default_value=default, description=description))
    return LaunchDescription([*args, OpaqueFunction(function=_graph)])
