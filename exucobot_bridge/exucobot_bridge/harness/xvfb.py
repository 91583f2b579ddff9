"""A private Xvfb display for renders without a screen (tests, `make demo --vr`, benchmarks).

Xvfb chooses a free display number itself (`-displayfd`) and reports it once it accepts
connections, so parallel test workers and other X servers never race for a number.
"""

from __future__ import annotations

import contextlib
import os
import select
import shutil
import subprocess
from collections.abc import Iterator

START_TIMEOUT_S = 30.0


class XvfbError(RuntimeError):
    """Xvfb is missing or did not start (the message says which, with Xvfb's own words)."""


@contextlib.contextmanager
def xvfb_display(size: str = "1280x1024x24") -> Iterator[str]:
    """Start Xvfb on a display it picks; yield ':N' while it runs, stop it afterwards."""
    binary = shutil.which("Xvfb")
    if binary is None:
        raise XvfbError("Xvfb is not installed (Debian package xvfb; `make setup` installs it)")
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen([binary, "-displayfd", str(write_fd), "-screen", "0", size,
                             "-nolisten", "tcp"], pass_fds=(write_fd,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    os.close(write_fd)
    try:
        ready, _, _ = select.select([read_fd], [], [], START_TIMEOUT_S)
        number = os.read(read_fd, 64).decode().strip() if ready else ""
        if not number.isdigit():
            proc.kill()
            _, err = proc.communicate(timeout=10)
            raise XvfbError(f"Xvfb did not report a display within {START_TIMEOUT_S:.0f} s "
                            f"(exit {proc.returncode}): {err.decode(errors='replace')[-500:]}")
        yield f":{number}"
    finally:
        os.close(read_fd)
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@contextlib.contextmanager
def display_env(display: str) -> Iterator[None]:
    """Set DISPLAY to `display` for the block, then restore what it was."""
    previous = os.environ.get("DISPLAY")
    os.environ["DISPLAY"] = display
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop("DISPLAY", None)
        else:
            os.environ["DISPLAY"] = previous
