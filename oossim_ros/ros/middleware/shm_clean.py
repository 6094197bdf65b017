"""Remove Fast DDS shared-memory files that a run left behind (a SIGKILLed process cannot
clean up): files in /dev/shm named fastrtps_* / sem.fastrtps_*, created since the run
started, that no live process has mapped or open. Used by run_sim.sh after a run."""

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
        print(f'run_sim: removed {len(removed)} shared-memory files left by killed processes')


if __name__ == '__main__':
    main()
