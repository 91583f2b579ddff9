"""A private Xvfb display for render tests (started and stopped by the test)."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest


def _free_display() -> int:
    for n in range(140, 240):
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            return n
    raise RuntimeError("no free X display number in :140..:239")


@contextlib.contextmanager
def xvfb_display(size: str = "1280x1024x24") -> Iterator[str]:
    """Start Xvfb on a free display, yield ':N'; skip the test if Xvfb is not installed."""
    binary = shutil.which("Xvfb")
    if binary is None:
        pytest.skip("Xvfb is not installed (Debian package xvfb); the render test needs it")
    n = _free_display()
    proc = subprocess.Popen([binary, f":{n}", "-screen", "0", size, "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 20.0
        while not Path(f"/tmp/.X11-unix/X{n}").exists():
            if proc.poll() is not None:
                pytest.skip(f"Xvfb :{n} exited: {proc.stderr.read().decode(errors='replace')}"
                            if proc.stderr else f"Xvfb :{n} exited")
            if time.monotonic() > deadline:
                raise RuntimeError(f"Xvfb :{n} did not come up in 20 s")
            time.sleep(0.05)
        yield f":{n}"
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@contextlib.contextmanager
def display_env(display: str) -> Iterator[None]:
    previous = os.environ.get("DISPLAY")
    os.environ["DISPLAY"] = display
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop("DISPLAY", None)
        else:
            os.environ["DISPLAY"] = previous
