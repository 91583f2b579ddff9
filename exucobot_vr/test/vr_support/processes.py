"""Helpers for tests that run vr_sync with mbs_sim and the mock Panda as real processes."""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from exucobot_bridge.harness.processes import NodeProcess

SOURCE_CONFIG = Path(__file__).resolve().parents[2] / "config" / "thesis_lab.yaml"


def thesis_lab_config() -> Path:
    installed = Path(sys.prefix) / "share" / "exucobot_vr" / "config" / "thesis_lab.yaml"
    return installed if installed.is_file() else SOURCE_CONFIG


def wait_for_log(proc: NodeProcess, text: str, timeout_s: float, count: int = 1,
                 after: int = 0, needs: Sequence[NodeProcess] = ()) -> int:
    """Wait until ``text`` appears ``count`` times in the process log past character ``after``;
    return the log position just past the last of them; fail with the log, at once when
    ``proc`` or a process it ``needs`` (e.g. the simulation it mirrors) has exited."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        log = proc.log()
        if log.count(text, after) >= count:
            end = after
            for _ in range(count):
                end = log.index(text, end) + len(text)
            return end
        if proc.popen.poll() is not None:
            break
        dead = [p for p in needs if p.popen.poll() is not None]
        if dead:
            raise AssertionError(
                f"{proc.name}: no {count}x '{text}': {dead[0].name} exited with "
                f"{dead[0].popen.poll()}:\n{dead[0].log()[-4000:]}")
        time.sleep(0.1)
    raise AssertionError(f"{proc.name}: no {count}x '{text}' within {timeout_s} s "
                         f"(exit {proc.popen.poll()}):\n{proc.log()[-4000:]}")


def with_logs_of(exc: AssertionError, procs: list[NodeProcess], chars: int = 2500) -> str:
    """The failure's text followed by the tail of every other process's log: a mirror that
    never saw a state is explained by the simulation's or the robot's log, not its own."""
    tails = "".join(f"\n--- {p.name} (exit {p.popen.poll()}), last {chars} characters:\n"
                    f"{p.log()[-chars:]}" for p in procs)
    return f"{exc}{tails}"


def read_frames(path: Path) -> tuple[np.ndarray, dict[str, Any]]:
    """(frames (n, 5): render_ns, stamp_ns, receive_ns, step, sim_time_s; the whole payload)."""
    payload = json.loads(path.read_text())
    frames = np.array(payload["frames"], dtype=float).reshape(-1, 5)
    return frames, payload


def placement_vr_m(log: str) -> np.ndarray:
    """The MBS origin in the VR frame from vr_sync's 'placed the model' line."""
    match = re.search(r"placed the model: MBS origin at \[([^\]]+)\] m", log)
    assert match, f"no placement in the log:\n{log[-3000:]}"
    return np.array([float(v) for v in match.group(1).split(",")])


@contextlib.contextmanager
def private_dir(prefix: str) -> Iterator[Path]:
    """A temporary directory of this test only: pytest's numbered basetemp directories are
    pruned by other pytest runs sharing /tmp, even while a test still uses them."""
    path = Path(tempfile.mkdtemp(prefix=f"exucobot_vr_{prefix}_"))
    try:
        yield path
    finally:
        if os.environ.get("EXUCOBOT_KEEP_TEST_LOGS"):
            print(f"kept {path}")
        else:
            shutil.rmtree(path, ignore_errors=True)
