"""Remove Fast DDS shared-memory files that a run left behind: files in /dev/shm named
fastrtps_* / sem.fastrtps_*, created since the run started, that no live process has
mapped or open. Used by run_sim.sh after a run, and by the launch files (the executable
``<prefix>/lib/oossim_ros/shm_clean``) once every node of the launch has ended.

Works around: a SIGKILLed process cannot remove its SHM segments and port files, and
Fast DDS reclaims them only if a process that shares them survives, so /dev/shm
fills up over many runs (eProsima/Fast-DDS#2790).
Delete when: run_sim.sh can rely on ``fastdds shm clean`` (Fast DDS's own tool, in the
venv) instead: it removes every unused file, not only this run's.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

SHM = Path('/dev/shm')


def in_use() -> set[str]:
    """Paths under /dev/shm that some process maps or holds open."""
    used: set[str] = set()
    for proc in Path('/proc').glob('[0-9]*'):
        try:
            for line in (proc / 'maps').read_text().splitlines():
                if '/dev/shm/' in line:
                    used.add(line[line.index('/dev/shm/'):].split(' (deleted)')[0])
            for fd in (proc / 'fd').iterdir():
                target = os.readlink(fd)
                if target.startswith('/dev/shm/'):
                    used.add(target)
        except OSError:
            continue
    return used


def clean(since: float) -> list[Path]:
    used = in_use()
    removed = []
    for f in SHM.iterdir():
        if not (f.name.startswith('fastrtps_') or f.name.startswith('sem.fastrtps_')):
            continue
        try:
            if f.stat().st_mtime < since or str(f) in used:
                continue
            f.unlink()
            removed.append(f)
        except OSError:
            continue
    return removed


def main() -> None:
    ap = argparse.ArgumentParser(prog='shm_clean')
    ap.add_argument('--since', type=float, required=True, help='run start, seconds since epoch')
    removed = clean(ap.parse_args().since)
    if removed:
        print(f'run_sim: removed {len(removed)} shared-memory files left by killed processes',
              flush=True)


if __name__ == '__main__':
    main()
