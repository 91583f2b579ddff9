"""Remove the Fast DDS shared-memory files that processes killed by the tests left behind.

A SIGKILLed ROS process leaves its `/dev/shm/fastrtps_*` segment and lock files; only files that
no live process maps or holds open are removed. Used by the workspace's conftest.py at the start
of each test session.
"""

from __future__ import annotations

import os
from pathlib import Path

SHM = Path("/dev/shm")
FASTDDS_PREFIXES = ("fastrtps_", "sem.fastrtps_")


def _shm_files_in_use() -> set[str]:
    """Paths under /dev/shm that a live process maps or has open."""
    used: set[str] = set()
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            for line in (proc / "maps").read_text().splitlines():
                if "/dev/shm/" in line:
                    used.add(line.split(maxsplit=5)[-1])
            for fd in (proc / "fd").iterdir():
                target = os.readlink(fd)
                if target.startswith("/dev/shm/"):
                    used.add(target)
        except OSError:  # the process ended meanwhile, or is not ours to read
            continue
    return used


def remove_stale_fastdds_segments() -> int:
    """Delete Fast DDS shared-memory files no live process uses; returns how many."""
    if not SHM.is_dir():
        return 0
    used = _shm_files_in_use()
    removed = 0
    for path in SHM.iterdir():
        if path.name.startswith(FASTDDS_PREFIXES) and str(path) not in used:
            try:
                path.unlink()
                removed += 1
            except OSError:
                pass
    return removed
