"""Stale Fast DDS shared-memory files are removed; files a live process uses are kept."""

from __future__ import annotations

import mmap
import os
from pathlib import Path

import pytest
from support.shm_cleanup import SHM, remove_stale_fastdds_segments

pytestmark = pytest.mark.skipif(not SHM.is_dir(), reason="no /dev/shm on this machine")


def test_an_unused_segment_is_removed_and_a_mapped_or_open_one_is_kept():
    tag = f"exucobot_test_{os.getpid()}"
    stale = SHM / f"fastrtps_{tag}_stale"
    mapped = SHM / f"fastrtps_{tag}_mapped"
    held = SHM / f"sem.fastrtps_{tag}_held"
    other = SHM / f"not_fastdds_{tag}"
    for p in (stale, mapped, held, other):
        p.write_bytes(b"\0" * 4096)
    try:
        with mapped.open("r+b") as f, mmap.mmap(f.fileno(), 4096), held.open("rb"):
            removed = remove_stale_fastdds_segments()
            assert removed >= 1
            assert not stale.exists()
            assert mapped.exists() and held.exists()  # this process maps / holds them
        assert other.exists()  # not a Fast DDS file: never touched
        remove_stale_fastdds_segments()
        assert not mapped.exists() and not held.exists()  # released: stale now
    finally:
        for p in (stale, mapped, held, other):
            Path(p).unlink(missing_ok=True)
