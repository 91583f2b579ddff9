"""Run franky-sim (a libfranka-protocol FR3 simulator, MuJoCo physics) as a process of its own.

franky-sim must not share a process with its client: in the same process it deadlocks. The
server binds to a loopback address of its own and prints the address to connect to once it
accepts connections; `FrankySim` waits for that line. Headless: franky-sim renders only when
asked to, so MuJoCo needs no display (MUJOCO_GL=egl is set anyway).

Pacing. franky-sim's own `franky-sim` command paces each 1 ms step with `sleep(1 ms − step
time)`; sleep overshoots, so its clock ran at 0.87× real time here (3.000 s of robot time in
3.46 s). A real robot's clock is a quartz at 1 kHz, and the references arrive in wall-clock time,
so a slow robot clock would overflow the jitter buffer. `python -m
exucobot_bridge.harness.franky_sim_server ADDRESS` (what `FrankySim` runs) therefore drives the
same server (`SimulationServer.run_once`) from absolute 1 ms deadlines: the robot clock keeps
wall-clock time on average; a step that is late is followed by immediate ones, so a stall of
the simulator process (this shared 2-core machine deschedules it for tens of ms) costs no robot
time. Only after more than CATCH_UP_LIMIT_S behind it re-synchronises instead of bursting: each
such drop leaves the robot clock behind the references for good and the streamer's lag recovery
skips the excess (with 50 ms, every test run under the suite's load skipped 11–130 samples).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import TracebackType

from exucobot_bridge.robot.backend import RobotConnectionError

# how far behind wall-clock time the simulated robot clock may fall and still catch up by
# stepping back to back (beyond it, the lost time is dropped), s
CATCH_UP_LIMIT_S = 0.5

READY_MARKER = "Connect to the server using"
PERIODS_MARKER = "franky-sim step periods:"


def executable() -> Path:
    """The franky-sim console script next to this interpreter."""
    return Path(sys.executable).parent / "franky-sim"


def loopback_address(seed: int) -> str:
    """A loopback address of its own for `seed` (e.g. a pid), so parallel runs do not collide."""
    return f"127.{(seed >> 16) % 250 + 3}.{(seed >> 8) % 256}.{seed % 250 + 2}"


class FrankySim:
    """`with FrankySim(address, log_path) as sim: ... sim.address` — started, ready, stopped."""

    def __init__(self, address: str, log_path: Path, start_timeout_s: float = 90.0,
                 verbose: bool = True, nice: int = -10) -> None:
        """verbose: franky-sim's -v; it then logs each motion's end ('Sent kMove response:
        ... status=kSuccess' after motion_finished), not every packet. nice: the simulator's
        CPU niceness (a robot's controller does not share the CPU with anything; applied when
        permitted)."""
        self.nice = nice
        self.verbose = verbose
        self.address = address
        self.log_path = log_path
        self.start_timeout_s = start_timeout_s
        self.popen: subprocess.Popen[bytes] | None = None

    def start(self) -> FrankySim:
        if not executable().is_file():
            raise RobotConnectionError(f"franky-sim is not installed ({executable()} missing)")
        env = dict(os.environ, PYTHONUNBUFFERED="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
        out = self.log_path.open("wb")
        args = [sys.executable, "-m", "exucobot_bridge.harness.franky_sim_server", self.address]
        if self.verbose:
            args.append("--verbose")
        self.popen = subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT, env=env,
                                      start_new_session=True, preexec_fn=self._renice)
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

    def _renice(self) -> None:
        with contextlib.suppress(OSError):  # not permitted: run at the inherited niceness
            os.nice(self.nice - os.nice(0))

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


class PeriodHistogram:
    """The simulator's own step period (10 µs bins to 20 ms, exact max, count >= 20 ms): when
    the loop sees a long period, this tells whether the simulated robot itself stalled."""

    BIN_S, BINS = 10e-6, 2000

    def __init__(self) -> None:
        import numpy as np

        self._np = np
        self.counts = np.zeros(self.BINS, dtype=np.int64)
        self.last: float | None = None
        self.max_s = 0.0
        self.gaps = 0

    def add(self, now_s: float) -> None:
        if self.last is not None:
            period = now_s - self.last
            self.counts[min(int(period / self.BIN_S), self.BINS - 1)] += 1
            self.max_s = max(self.max_s, period)
            self.gaps += period >= 0.020
        self.last = now_s

    def summary(self) -> dict[str, float | int | None]:
        n = int(self.counts.sum())
        cumulative = self._np.cumsum(self.counts)

        def pct(q: float) -> float | None:
            if not n:
                return None
            i = min(int(self._np.searchsorted(cumulative, q * n)), self.BINS - 1)
            return round((i + 0.5) * self.BIN_S * 1e3, 3)

        return {"steps": n, "p50_ms": pct(0.5), "p99_ms": pct(0.99), "p999_ms": pct(0.999),
                "max_ms": round(self.max_s * 1e3, 3), "gaps_ge_20ms": int(self.gaps)}


def step_period_summary(log: str) -> dict[str, float | int | None] | None:
    """The step-period summary a stopped simulator printed into its log, if any."""
    for line in reversed(log.splitlines()):
        if line.startswith(PERIODS_MARKER):
            parsed: dict[str, float | int | None] = json.loads(line[len(PERIODS_MARKER):])
            return parsed
    return None


def serve(address: str, verbose: bool) -> None:
    """Run one simulated FR3 on `address` until SIGINT/SIGTERM, paced by 1 ms deadlines."""
    import logging

    import franky_sim
    from franky_sim.mujoco_simulator import MujocoSimulator

    logging.basicConfig(level=logging.DEBUG if verbose else logging.WARNING,
                        format="%(asctime)s - %(levelname)s - %(message)s")
    logging.getLogger("numba").setLevel(logging.WARNING)
    stop: list[bool] = []  # set by SIGINT/SIGTERM (a KeyboardInterrupt may be swallowed)

    def on_signal(*_: object) -> None:
        stop.append(True)

    with MujocoSimulator(enable_visualization=False) as sim:
        robot = sim.add_robot()
        with franky_sim.SimulationServer(sim, hostname_candidates=[address]) as server:
            signal.signal(signal.SIGINT, on_signal)
            signal.signal(signal.SIGTERM, on_signal)
            print(f"{READY_MARKER} '{robot.hostname}' as the robot IP address", flush=True)
            deadline = time.monotonic()
            periods = PeriodHistogram()
            while not stop:
                server.run_once(realtime=False)
                periods.add(time.monotonic())
                deadline += 1e-3
                delay = deadline - time.monotonic()
                if delay > 0.0:
                    time.sleep(delay)
                elif delay < -CATCH_UP_LIMIT_S:
                    deadline = time.monotonic()
            print(f"{PERIODS_MARKER} {json.dumps(periods.summary())}", flush=True)
            print("franky-sim: stopped", flush=True)


if __name__ == "__main__":
    serve(sys.argv[1], "--verbose" in sys.argv[2:])
