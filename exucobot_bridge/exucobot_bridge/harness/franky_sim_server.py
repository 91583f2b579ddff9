"""Run franky-sim (a libfranka-protocol FR3 simulator, MuJoCo physics) as a process of its own.

franky-sim must not share a process with its client: in the same process it deadlocks. The
server binds to a loopback address of its own and prints the address to connect to once it
accepts connections; `FrankySim` waits for that line. Headless: franky-sim renders only when
asked to, so MuJoCo needs no display (MUJOCO_GL=egl is set anyway).

`python -m exucobot_bridge.harness.franky_sim_server ADDRESS [--lockstep]` (what `FrankySim`
runs) drives franky-sim's own server pieces (`SimulationServer`: a `FrankaRobotServer` per robot
over a `MujocoSimulator`) in one of two pacings. In both, a step is: process the commands that
arrived (TCP requests, UDP motion commands), advance MuJoCo by 1 ms, send the state; the robot
clock libfranka reports (`RobotState.time`) is the state's message id, i.e. 1 ms per step.

Realtime (the default; `tools/demo.py --robot fr3`, the real-process tests). franky-sim's own
`franky-sim` command paces each step with `sleep(1 ms − step time)`; sleep overshoots, so its
clock runs slower than real time. A real robot's clock is a quartz at 1 kHz, and the references
arrive in wall-clock time, so a slow robot clock would overflow the jitter buffer. This server
therefore steps on absolute 1 ms deadlines: the robot clock keeps wall-clock time on average; a
step that is late is followed by immediate ones, so a stall of the simulator process costs no
robot time. Only after more than CATCH_UP_LIMIT_S behind it re-synchronises instead of
bursting (each such drop leaves the robot clock behind the references for good). Under load the
simulator cannot keep up, and its clock then falls behind wall-clock time anyway.

Lockstep (`--lockstep`; harness/fr3_lockstep.py). While a motion runs, the robot steps once per
motion command it receives, whatever the load: the client sends a command answering the state it
read (libfranka stamps the command with that state's message id), the server steps and answers
with the next state. pylibfranka, the libfranka protocol and MuJoCo's dynamics are unchanged;
only the wall-clock deadline is gone. Outside that exchange no command is to be waited for:
while no motion runs (connecting, `read_once`, error recovery) and from the start of a motion
until its first command (libfranka's `startMotion` waits for a state showing the motion, its
first `readOnce` for one more). Then the robot clock ticks on 1 ms deadlines as in realtime
mode, but MuJoCo is not stepped: the robot holds its pose exactly, so what it does depends only
on the commands it got, not on how long the client took to send the first one (the same
commands give bit-identical motions). States sent in that window may still sit unread in the
client's socket when its first command arrives; a command answering an older state than the
last one sent is therefore taken as the current command without a step (the client reads the
newer state at once and answers it), so from the first stepped command on every command is
answered by exactly one 1 ms step. In this mode the state's `control_command_success_rate` is
the share of the motion's last 100 ticks that carried a command (0 until its first command),
so a client can tell when the exchange has begun (> 0) and that it ran for 100 ms without a
free tick (1.0).
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path
from types import TracebackType
from typing import Any

from exucobot_bridge.robot.backend import RobotConnectionError

# how far behind wall-clock time the simulated robot clock may fall and still catch up by
# stepping back to back (beyond it, the lost time is dropped), s
CATCH_UP_LIMIT_S = 0.5

# SCHED_FIFO priority of a lockstep simulator, when permitted. libfranka gives up on a state
# that has not come within 1 s (its UDP receive timeout: a NetworkException ends the motion),
# and in lockstep the simulator is the one party with a deadline: on a CPU shared with other
# niced loops and test suites a niced process can be descheduled for longer than that, a robot
# error no command caused. It waits in select() between commands, so it holds no CPU for long.
LOCKSTEP_RT_PRIORITY = 10

READY_MARKER = "Connect to the server using"
PERIODS_MARKER = "franky-sim step periods:"
LOCKSTEP_MARKER = "franky-sim lockstep ticks:"


PARENT_ENV = "EXUCOBOT_FRANKY_SIM_PARENT"
"""The pid of the process that started the simulator: it stops when that process is gone. A
test process that is killed (no context exit) left one behind stepping MuJoCo at nice -10 for
24 min, taking 0.8 of a core from every later run."""
PARENT_POLL_S = 0.5


def _stop_when_parent_ends(stop: list[bool]) -> None:
    """A daemon thread that sets `stop` once the process named by PARENT_ENV has ended (this
    process is re-parented). Not PR_SET_PDEATHSIG: that fires when the parent's *thread*
    ends, and simulators are started from worker threads."""
    import threading
    parent = int(os.environ.get(PARENT_ENV, "0") or 0)
    if parent <= 0:
        return

    def watch() -> None:
        while not stop:
            if os.getppid() != parent:
                print("franky-sim: the process that started it ended; stopping", flush=True)
                stop.append(True)
                return
            time.sleep(PARENT_POLL_S)
    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def executable() -> Path:
    """The franky-sim console script next to this interpreter."""
    return Path(sys.executable).parent / "franky-sim"


def loopback_address(seed: int) -> str:
    """A loopback address of its own for `seed` (e.g. a pid), so parallel runs do not collide."""
    return f"127.{(seed >> 16) % 250 + 3}.{(seed >> 8) % 256}.{seed % 250 + 2}"


_addresses = itertools.count()


def next_loopback_address() -> str:
    """A loopback address not yet handed out in this process (64 per process, then reused)."""
    return loopback_address(os.getpid() * 64 + next(_addresses) % 64)


class FrankySim:
    """`with FrankySim(address, log_path) as sim: ... sim.address` — started, ready, stopped."""

    def __init__(self, address: str, log_path: Path, start_timeout_s: float = 90.0,
                 verbose: bool = True, nice: int = -10, lockstep: bool = False) -> None:
        """verbose: franky-sim's -v; it then logs each motion's end ('Sent kMove response:
        ... status=kSuccess' after motion_finished), not every packet. nice: the simulator's
        CPU niceness (a robot's controller does not share the CPU with anything; applied when
        permitted). lockstep: step once per motion command instead of on 1 ms deadlines (see
        the module docstring)."""
        self.nice = nice
        self.lockstep = lockstep
        self.verbose = verbose
        self.address = address
        self.log_path = log_path
        self.start_timeout_s = start_timeout_s
        self.popen: subprocess.Popen[bytes] | None = None

    def start(self) -> FrankySim:
        if not executable().is_file():
            raise RobotConnectionError(f"franky-sim is not installed ({executable()} missing)")
        env = dict(os.environ, PYTHONUNBUFFERED="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"),
                   **{PARENT_ENV: str(os.getpid())})
        out = self.log_path.open("wb")
        args = [sys.executable, "-m", "exucobot_bridge.harness.franky_sim_server", self.address]
        if self.verbose:
            args.append("--verbose")
        if self.lockstep:
            args.append("--lockstep")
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
        if self.lockstep:  # not permitted: the niceness alone
            with contextlib.suppress(OSError, AttributeError):
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(LOCKSTEP_RT_PRIORITY))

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


class LockstepPacer:
    """When the lockstep server steps one `FrankaRobotServer`, and what it reports about it.

    It sees each UDP motion command as franky-sim handles it (the command's message id is the
    id of the state the client answered) and the id of the last state sent; it supplies the
    state's `control_command_success_rate` (the share of the motion's last SUCCESS_WINDOW ticks
    that carried a command). franky-sim exposes none of this, so this class reaches into
    `FrankaServer`'s private attributes, in this one place; a franky-sim that renamed them is
    refused by name at construction."""

    SUCCESS_WINDOW = 100

    def __init__(self, robot_server: Any) -> None:
        for name in ("_FrankaServer__message_id", "_FrankaServer__udp_socket",
                     "_FrankaServer__server_socket", "_handle_udp_command", "_get_state_bytes",
                     "current_motion_id", "robot_state"):
            if name not in dir(robot_server):  # dir: a property is not evaluated
                raise RuntimeError(f"franky-sim's FrankaRobotServer has no {name!r}: this "
                                   "franky-sim version cannot run in lockstep")
        self._rs = robot_server
        self._handle = robot_server._handle_udp_command
        robot_server._handle_udp_command = self._on_command
        robot_server._get_state_bytes = self._state_bytes
        self._answered = False      # a command answering the last state sent was handled
        self._commands_in_motion = 0
        self._motion_id = 0
        self._window: list[bool] = []
        self.ticks = 0
        self.command_steps = 0
        self.stale_commands = 0

    def _on_command(self, data: bytes) -> None:
        (message_id,) = struct.unpack_from("<Q", data)
        self._commands_in_motion += 1
        if message_id == self._last_sent_id():
            self._answered = True
        else:
            self.stale_commands += 1
        self._handle(data)

    def _last_sent_id(self) -> int:
        return int(self._rs._FrankaServer__message_id) - 1

    def _state_bytes(self) -> bytes:
        rate = sum(self._window) / self.SUCCESS_WINDOW
        return bytes(self._rs.robot_state.replace(control_command_success_rate=rate).pack_state())

    @property
    def free_running(self) -> bool:
        """True when no motion command is to be waited for: no motion runs, or the running
        one has had no command yet (then the robot steps on 1 ms deadlines)."""
        motion_id = int(self._rs.current_motion_id)
        if motion_id != self._motion_id:
            self._motion_id, self._commands_in_motion = motion_id, 0
            self._window.clear()
        return motion_id == 0 or self._commands_in_motion == 0

    def sockets(self) -> list[Any]:
        """The sockets a command may arrive on (listening, TCP client, UDP), as far as open."""
        rs = self._rs
        return [sock for sock in (rs._FrankaServer__server_socket, rs._tcp_socket,
                                  rs._FrankaServer__udp_socket) if sock is not None]

    def take_answered(self) -> bool:
        """Whether a command answering the last state arrived since the last call."""
        answered, self._answered = self._answered, False
        return answered

    def ticked(self, commanded: bool) -> None:
        """Book one tick of the robot clock (`commanded`: it carried a motion command and
        stepped MuJoCo)."""
        self.ticks += 1
        self.command_steps += commanded
        self._window.append(commanded)
        if len(self._window) > self.SUCCESS_WINDOW:
            del self._window[0]


def _serve_lockstep(server: Any, pacer: LockstepPacer, stop: list[bool],
                    periods: PeriodHistogram) -> None:
    """Lockstep pacing (module docstring) of the one robot of `server` until `stop`."""
    import select

    (robot_server,) = server.robot_servers
    deadline = time.monotonic()
    while not stop:
        timeout = max(0.0, deadline - time.monotonic()) if pacer.free_running else 0.05
        with contextlib.suppress(InterruptedError):
            select.select(pacer.sockets(), [], [], timeout)
        robot_server.process_commands()
        commanded = pacer.take_answered()
        now = time.monotonic()
        if commanded or (pacer.free_running and now >= deadline):
            if commanded or pacer.ticks == 0:  # franky-sim has no state before its first step
                server.sim.step()
            pacer.ticked(commanded)
            robot_server.send_state()
            periods.add(now)
            deadline = now + 1e-3 if commanded else max(deadline + 1e-3, now - CATCH_UP_LIMIT_S)


def lockstep_counts(log: str) -> dict[str, int] | None:
    """The counts a stopped lockstep simulator printed into its log, if any: `ticks` (states
    sent), `command_steps` (ticks that answered a motion command: MuJoCo steps), and
    `stale_commands` (commands taken without a tick, module docstring)."""
    for line in reversed(log.splitlines()):
        if line.startswith(LOCKSTEP_MARKER):
            parsed: dict[str, int] = json.loads(line[len(LOCKSTEP_MARKER):])
            return parsed
    return None


def serve(address: str, verbose: bool, lockstep: bool = False) -> None:
    """Run one simulated FR3 on `address` until SIGINT/SIGTERM, paced by 1 ms deadlines or, with
    `lockstep`, by the motion commands it receives (module docstring)."""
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
            pacer = LockstepPacer(server.robot_servers[0]) if lockstep else None
            signal.signal(signal.SIGINT, on_signal)
            signal.signal(signal.SIGTERM, on_signal)
            _stop_when_parent_ends(stop)
            print(f"{READY_MARKER} '{robot.hostname}' as the robot IP address", flush=True)
            periods = PeriodHistogram()
            if pacer is not None:
                _serve_lockstep(server, pacer, stop, periods)
                counts = {"ticks": pacer.ticks, "command_steps": pacer.command_steps,
                          "stale_commands": pacer.stale_commands}
                print(f"{LOCKSTEP_MARKER} {json.dumps(counts)}", flush=True)
            deadline = time.monotonic()
            while not stop and pacer is None:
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
    serve(sys.argv[1], "--verbose" in sys.argv[2:], "--lockstep" in sys.argv[2:])
