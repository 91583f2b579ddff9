"""Run franky-sim (a libfranka-protocol FR3 simulator, MuJoCo physics) as a process of its own.

franky-sim must not share a process with its client: in the same process it deadlocks. It binds
the robot server to a loopback address (`--hostname`) and prints the address to connect to once
it accepts connections; `FrankySim` waits for that line. Headless: franky-sim renders only with
`--render`, so MuJoCo needs no display (MUJOCO_GL=egl is set anyway).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import TracebackType

from exucobot_bridge.robot.backend import RobotConnectionError

READY_MARKER = "Connect to the server using"


def executable() -> Path:
    """The franky-sim console script next to this interpreter."""
    return Path(sys.executable).parent / "franky-sim"


def loopback_address(seed: int) -> str:
    """A loopback address of its own for `seed` (e.g. a pid), so parallel runs do not collide."""
    return f"127.{(seed >> 16) % 250 + 3}.{(seed >> 8) % 256}.{seed % 250 + 2}"


class FrankySim:
    """`with FrankySim(address, log_path) as sim: ... sim.address` — started, ready, stopped."""

    def __init__(self, address: str, log_path: Path, start_timeout_s: float = 90.0) -> None:
        self.address = address
        self.log_path = log_path
        self.start_timeout_s = start_timeout_s
        self.popen: subprocess.Popen[bytes] | None = None

    def start(self) -> FrankySim:
        exe = executable()
        if not exe.is_file():
            raise RobotConnectionError(f"franky-sim is not installed ({exe} missing)")
        env = dict(os.environ, PYTHONUNBUFFERED="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
        out = self.log_path.open("wb")
        self.popen = subprocess.Popen([str(exe), "--simulator", "mujoco", "--hostname",
                                       self.address], stdout=out, stderr=subprocess.STDOUT,
                                      env=env, start_new_session=True)
        out.close()
        deadline = time.monotonic() + self.start_timeout_s
        while time.monotonic() < deadline:
            if READY_MARKER in self.log():
                time.sleep(0.2)
                return self
            if self.popen.poll() is not None:
                raise RobotConnectionError(f"franky-sim exited with code {self.popen.returncode} "
                                           f"before it was ready:\n{self.log()[-2000:]}")
            time.sleep(0.1)
        self.stop()
        raise RobotConnectionError(f"franky-sim did not become ready within "
                                   f"{self.start_timeout_s} s:\n{self.log()[-2000:]}")

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    @property
    def alive(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def stop(self, timeout_s: float = 10.0) -> None:
        if self.popen is None or self.popen.poll() is not None:
            return
        self.popen.send_signal(signal.SIGINT)
        try:
            self.popen.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()

    def __enter__(self) -> FrankySim:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()
