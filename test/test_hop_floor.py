"""The transport-floor benchmark runs real rclpy processes and reports consistent figures."""

import json
import os
import subprocess
import sys

from conftest import ROOT, next_domain_id


def test_hop_floor_between_two_processes_reports_the_chain_bound():
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()))
    code = ('import json; from oossim_ros.tools.hop_floor import measure; '
            'print(json.dumps(measure(100)))')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                       timeout=120, env=env, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    fig = json.loads(r.stdout.strip().splitlines()[-1])
    assert 0 < fig['hop_p50_us'] <= fig['hop_p99_us']
    assert abs(fig['chain_steps_per_s'] * 5 * fig['hop_p50_us'] * 1e-6 - 1) < 1e-9
