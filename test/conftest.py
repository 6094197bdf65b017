"""Shared fixtures: run the real node graph through scripts/run_sim.sh."""

import contextlib
import itertools
import os
import signal
import subprocess
from pathlib import Path

import pytest

from oossim_ros.ros.middleware.domain_ids import domain_for_test

ROOT = Path(__file__).resolve().parents[1]
_domains = itertools.count()


def pytest_configure(config):
    config.addinivalue_line('markers', 'graph: starts processes (node graphs, the real ros2 CLI '
                            'or launch, tools in processes of their own)')
    config.addinivalue_line('markers', 'slow: starts no process but takes long (a whole '
                            'simulated scenario in the pure loop)')
    config.addinivalue_line('markers', 'unit: neither graph nor slow: scripts/test.sh -m unit')


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker('graph') is None and item.get_closest_marker('slow') is None:
            item.add_marker(pytest.mark.unit)


# what libraries run to find a shared library (ctypes.util.find_library): not a test's process
_LIBRARY_LOOKUP = ('ldconfig', 'gcc', 'cc', 'ld', 'objdump', 'uname')


@pytest.fixture(autouse=True)
def _unit_tests_start_no_process(request, monkeypatch):
    """A test marked unit that starts a process fails (it belongs to the graph tests)."""
    if request.node.get_closest_marker('graph') is None:
        start = subprocess.Popen.__init__

        def refuse(self, args, *more, **kwargs):
            first = args[0] if isinstance(args, (list, tuple)) else str(args).split()[0]
            if os.path.basename(str(first)) in _LIBRARY_LOOKUP:
                return start(self, args, *more, **kwargs)
            raise AssertionError(f'{request.node.nodeid} starts a process ({first}): mark '
                                 'it pytest.mark.graph')
        monkeypatch.setattr(subprocess.Popen, '__init__', refuse)


def next_domain_id() -> int:
    """A ROS_DOMAIN_ID of its own for every run (215-232, middleware.domain_ids), pid-based
    so that parallel test sessions differ."""
    return domain_for_test(os.getpid() * 7 + next(_domains))


def start_graph(args, env) -> subprocess.Popen:
    """scripts/run_sim.sh ARGS in a process group of its own, which its nodes share. Not a
    session of its own: that lost recorded messages in parallel runs (likely the
    scheduler's per-session autogroup starving the recorders)."""
    return subprocess.Popen(['bash', str(ROOT / 'scripts' / 'run_sim.sh'), *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            process_group=0)


def wait_graph(proc: subprocess.Popen, timeout: float) -> subprocess.CompletedProcess:
    """Its result; past ``timeout`` it gets SIGINT (run_sim stops its graph), then its
    process group SIGKILL, and TimeoutExpired is raised: no node outlives its test (an
    orphaned graph cross-talks with a later run on the same domain)."""
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.communicate(timeout=20)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def run_graph(args, env, timeout: float = 240) -> subprocess.CompletedProcess:
    return wait_graph(start_graph(args, env), timeout)


class SimRun:
    def __init__(self, proc: subprocess.CompletedProcess, bag: Path):
        self.proc, self.bag = proc, bag
        self.returncode, self.stdout, self.stderr = proc.returncode, proc.stdout, proc.stderr


@pytest.fixture
def run_sim(tmp_path):
    def run(*args: str, name: str = 'bag', timeout: float = 240) -> SimRun:
        bag = tmp_path / name
        env = dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id()))
        proc = run_graph([*args, '--out', bag], env, timeout)
        return SimRun(proc, bag)
    return run
