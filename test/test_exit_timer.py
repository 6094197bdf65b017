"""arm_exit ends the process with the chosen status even while the GIL is held."""

import pytest
import subprocess
import sys
import time

SCRIPT = '''
import ctypes, sys
from oossim_ros.ros.middleware.exit_timer import arm_exit
assert arm_exit(0.3, int(sys.argv[1]))
ctypes.PyDLL(None).sleep(20)    # a C call that keeps the GIL: no Python thread can run
sys.exit(99)
'''


def run(code: int) -> tuple[int, float]:
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, '-c', SCRIPT, str(code)], timeout=30)
    return r.returncode, time.monotonic() - t0


@pytest.mark.graph
def test_fires_with_its_status_while_the_gil_is_held():
    for code in (0, 7):
        rc, seconds = run(code)
        assert rc == code
        assert seconds < 10.0           # well before the 20 s sleep would end

