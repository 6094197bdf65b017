"""The processes of a run, found by the ROS_DOMAIN_ID they were started with (each run
has its own domain)."""

from __future__ import annotations

from pathlib import Path


def in_domain(domain: int) -> dict[int, list[bytes]]:
    """PID -> command line of every live process started with this ROS_DOMAIN_ID."""
    out = {}
    for proc in Path('/proc').glob('[0-9]*'):
        try:
            env = (proc / 'environ').read_bytes().split(b'\0')
            cmd = (proc / 'cmdline').read_bytes().split(b'\0')
        except OSError:
            continue
        if f'ROS_DOMAIN_ID={domain}'.encode() in env:
            out[int(proc.name)] = cmd
    return out


def nodes_in_domain(domain: int) -> dict[int, str]:
    """PID -> node (executable) name of the graph's processes of this domain."""
    out = {}
    for pid, cmd in in_domain(domain).items():
        exe = next((c for c in cmd if b'/lib/oossim_ros/' in c), None)
        if exe is not None:
            out[pid] = Path(exe.decode()).name
    return out
