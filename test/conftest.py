"""Shared fixtures: run the real node graph through scripts/run_sim.sh."""

import itertools
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_domains = itertools.count()


def next_domain_id() -> int:
    """A ROS_DOMAIN_ID of its own for every run: 200-232 (run_sim.sh picks 1-99 by
    default), pid-based so that parallel test sessions differ."""
    return 200 + (os.getpid() * 7 + next(_domains)) % 33


class SimRun:
    def __init__(self, proc: subprocess.CompletedProcess, bag: Path):
        self.proc, self.bag = proc, bag
        self.returncode, self.stdout, self.stderr = proc.returncode, proc.stdout, proc.stderr


@pytest.fixture
def run_sim(tmp_path):
    def run(*args: str, name: str = 'bag', timeout: float = 240) -> SimRun:
        bag = tmp_path / name
        env = dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id()))
        proc = subprocess.run(['bash', str(ROOT / 'scripts' / 'run_sim.sh'), *args,
                               '--out', str(bag)], capture_output=True, text=True,
                              timeout=timeout, env=env)
        return SimRun(proc, bag)
    return run
