"""Stale Fast DDS shared-memory files are removed with Fast DDS's own cleaner (`fastdds shm
clean`, shipped in the venv), which conftest.py runs at the start of a test session: a
SIGKILLed participant's segment goes, a live participant's stays and keeps working."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from exucobot_bridge.harness.dds_domain import fresh_domain
from exucobot_bridge.harness.processes import stop_process

SHM = Path("/dev/shm")
FASTDDS = Path(sys.prefix) / "bin" / "fastdds"
SEGMENT = re.compile(r"^fastrtps_[0-9a-f]{16}$")  # a participant's segment (ports are shared)
PARTICIPANT = Path(__file__).parent / "support" / "shm_participant.py"

pytestmark = [pytest.mark.dds, pytest.mark.beside_sessions,
              pytest.mark.skipif(not SHM.is_dir(), reason="no /dev/shm on this machine")]


def _segments() -> set[str]:
    return {p.name for p in SHM.iterdir() if SEGMENT.match(p.name)}


def _participant(topic: str, env: dict[str, str]) -> tuple[subprocess.Popen[str], set[str]]:
    """Start one; return it and the segment it created (waits until it exists)."""
    before = _segments()
    proc = subprocess.Popen([sys.executable, str(PARTICIPANT), topic], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    deadline = time.monotonic() + 30.0
    while not (_segments() - before):
        assert time.monotonic() < deadline, "the participant created no shared-memory segment"
        time.sleep(0.05)
    return proc, _segments() - before


def test_fastdds_cleans_a_killed_participants_segment_and_keeps_a_live_ones() -> None:
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    live, live_segments = _participant("/shm_cleanup_test", env)
    dead, dead_segments = _participant("/shm_cleanup_test", env)
    try:
        dead.kill()
        dead.wait(10)
        assert dead_segments <= _segments(), "a SIGKILL leaves the segment behind"
        cleaned = subprocess.run([str(FASTDDS), "shm", "clean"], capture_output=True,
                                 text=True, timeout=60)
        assert cleaned.returncode == 0, cleaned.stdout + cleaned.stderr
        assert re.search(r"[1-9]\d* zombie segments cleaned", cleaned.stdout), cleaned.stdout
        assert not dead_segments & _segments(), "the dead participant's segment is still there"
        assert live_segments <= _segments(), "the live participant's segment was removed"
        assert live.poll() is None, "the live participant died"
    finally:
        stop_process(live, timeout_s=10.0)
        if dead.poll() is None:
            dead.kill()
