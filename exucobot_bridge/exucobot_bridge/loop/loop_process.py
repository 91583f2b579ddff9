"""Start the control loop in a process of its own and talk to it through shared memory.

The node process never runs the 1 kHz loop: with an rclpy executor in the same interpreter the
loop's period suffers (its tail roughly doubles; issue #5). `LoopProcess` owns
the shared memory block; the child only attaches to it.
"""

from __future__ import annotations

import contextlib
import gc
import multiprocessing as mp
import os
import queue
import signal
import sys
import time
import warnings
from dataclasses import dataclass
from multiprocessing import shared_memory
from typing import TYPE_CHECKING

import numpy as np

from exucobot_bridge.errors import ExucobotBridgeError
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.loop_config import LoopConfig, robot_limits
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.backend import CallbackRobotBackend, RobotBackend
from exucobot_bridge.trajectory.reference_sample import ReferenceSample

if TYPE_CHECKING:
    from multiprocessing.queues import Queue


class BackendUnavailableError(ExucobotBridgeError, ValueError):
    """The configured robot backend cannot be used (robot unreachable, simulator not running,
    library missing); the message says why. A ValueError, so a node refuses to start with it."""


def make_backend(config: LoopConfig) -> RobotBackend | CallbackRobotBackend:
    """The configured robot, connected. Raises ConfigError / RobotConnectionError naming why not."""
    if config.backend == "mock":
        from exucobot_bridge.robot.mock_panda import MockPanda

        return MockPanda(config.mock)
    if config.backend == "fr3":
        from exucobot_bridge.robot.fr3_backend import Fr3Backend

        return Fr3Backend(config.franka, robot_limits(config))
    if config.backend == "panda":
        from exucobot_bridge.robot.panda_backend import PandaBackend

        return PandaBackend(config.franka)
    raise BackendUnavailableError(f"unknown backend {config.backend!r}")


def _buffer(shm: shared_memory.SharedMemory) -> memoryview:
    buf = shm.buf
    if buf is None:
        raise BackendUnavailableError(f"shared memory {shm.name} is closed")
    return buf


def _loop_main(shm_name: str, config: LoopConfig, error_queue: Queue[str]) -> None:
    from exucobot_bridge.loop.control_loop import ControlLoop

    # A spawned child shares its parent's resource tracker, so attaching registers nothing new
    # and the segment stays until the node process unlinks it.
    shm = shared_memory.SharedMemory(name=shm_name)
    try:
        os.nice(config.loop_nice - os.nice(0))
    except OSError as exc:
        print(f"control loop: cannot set niceness {config.loop_nice} ({exc}); running at "
              f"{os.nice(0)}", file=sys.stderr)
    loop: ControlLoop | None = None
    channels: LoopChannels | None = None
    try:
        channels = LoopChannels(_buffer(shm))
        try:
            loop = ControlLoop(config, make_backend(config), channels)
        except Exception as exc:  # reported to the node, which logs it by name
            error_queue.put(f"{type(exc).__name__}: {exc}")
            return
        error_queue.put("")
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the node decides when to stop

        def on_sigterm(*_: object) -> None:
            if loop is not None:
                loop.request_stop()

        signal.signal(signal.SIGTERM, on_sigterm)
        loop.run()
        if config.period_histogram_path:
            write_period_summary(config.period_histogram_path, channels)
    finally:
        close = getattr(loop.backend if loop is not None else None, "close", None)
        if callable(close):
            close()  # disconnect from the robot
        loop = None  # the loop's own views of the segment (cycles: collected)
        gc.collect()
        try:
            if channels is not None:
                channels.release()
            shm.close()
        except BufferError as exc:  # the mapping ends with this process; the node unlinks
            print(f"control loop: shared memory {shm_name} left mapped until exit: {exc}",
                  file=sys.stderr)


def loop_period_summary(channels: LoopChannels) -> dict[str, object]:
    """Loop-period statistics from the shared histogram (10 µs bins) and state slot: ticks,
    p50/p99/p99.9 (bin centres, ms), exact max (ms), periods >= 20 ms, the raw histogram."""
    hist = channels.period_histogram.copy()
    words = np.zeros(L.STATE_WORDS)
    channels.state.read_into(words)
    state = L.state_fields(words)
    n = int(hist.sum())
    centres_ms = (np.arange(L.HIST_BINS) + 0.5) * L.HIST_BIN_S * 1e3
    cumulative = np.cumsum(hist)

    def pct(q: float) -> float:
        i = min(int(np.searchsorted(cumulative, q * n)), L.HIST_BINS - 1)
        return round(float(centres_ms[i]), 3)

    nonzero = np.nonzero(hist)[0]
    return {"periods": n, "p50_ms": pct(0.5) if n else None, "p99_ms": pct(0.99) if n else None,
            "p999_ms": pct(0.999) if n else None,
            "max_ms": float(state["period_max_s"]) * 1e3,
            "gaps_ge_20ms": int(state["gaps"]),
            "over_1_5ms": int(state["overruns"]),
            "missed_robot_ticks": int(state["missed_ticks"]),
            "robot_clock_step_max_ms": int(state["robot_step_max_ns"]) * 1e-6,
            "ticks": int(state["tick"]),
            "histogram_bin_ms": L.HIST_BIN_S * 1e3,
            "histogram": {str(int(i)): int(hist[i]) for i in nonzero}}


def write_period_summary(path: str, channels: LoopChannels) -> None:
    import json

    with open(path, "w") as out:
        json.dump(loop_period_summary(channels), out)


SNAPSHOT_STUCK_S = 1.0
"""How long a write may stay in progress before the node takes the loop's writer as stopped, s
(the robot itself aborts after 20 ms without a command: beyond this the motion is lost anyway,
and the process-alive check reports a dead loop separately)."""


@dataclass(frozen=True)
class LoopSnapshot:
    """The loop's latest published tick, decoded (node side)."""

    version: int
    record: np.ndarray
    """STATE_WORDS float64 words (loop_layout.STATE_DTYPE), this snapshot's own copy."""
    fields: np.void
    """The same words by name (a view of `record`): `snap.fields["errors"]`."""


def start_wait_reason(config: LoopConfig) -> str:
    """What a loop that did not start was most likely waiting for: a real robot's address."""
    if config.backend not in ("fr3", "panda"):
        return ""
    return (f": the {config.backend} backend did not connect to franka.robot_ip="
            f"{config.franka.robot_ip.strip()!r} (is the robot on and reachable from this PC, "
            "its FCI activated, the address right?)")


class LoopProcess:
    """Owns the shared memory and the loop process. Node-side API; one writer (the node)."""

    def __init__(self, config: LoopConfig, start_timeout_s: float = 30.0) -> None:
        self.config = config
        self.terminated = False  # close() had to terminate the loop process
        self._shm: shared_memory.SharedMemory | None = shared_memory.SharedMemory(
            create=True, size=L.regions().total)
        self.shm_name = self._shm.name
        self._still_mapped: shared_memory.SharedMemory | None = None
        buf = _buffer(self._shm)
        buf[:] = b"\0" * len(buf)
        self.channels = LoopChannels(buf)
        del buf
        self._command = np.zeros(L.COMMAND_WORDS)
        ctx = mp.get_context("spawn")
        errors: Queue[str] = ctx.Queue()
        self._process = ctx.Process(target=_loop_main, args=(self.shm_name, config, errors),
                                    name="exucobot-control-loop", daemon=False)
        self._process.start()
        message: str | None = None
        deadline = time.monotonic() + start_timeout_s
        while message is None and time.monotonic() < deadline and self._process.is_alive():
            with contextlib.suppress(queue.Empty):
                message = errors.get(timeout=0.1)
        if message is None:
            exitcode = self._process.exitcode
            self.close()
            raise BackendUnavailableError(
                f"control loop process did not start within {start_timeout_s} s"
                + (f" (it exited with code {exitcode})" if exitcode is not None else "")
                + start_wait_reason(config))
        if message:
            self.close()
            raise BackendUnavailableError(f"control loop could not start: {message}")

    @property
    def alive(self) -> bool:
        return self._process.is_alive()

    def push_sample(self, sample: ReferenceSample) -> bool:
        """Queue a reference sample for the loop; False if the ring was full (counted)."""
        return self.channels.ring.push(sample)

    def _write_command(self) -> None:
        self.channels.command.write(self._command)

    def push_user_wrench(self, wrench_base: np.ndarray, sent_wall_ns: int) -> bool:
        """Queue the user's wrench, sent at `sent_wall_ns` (this machine's wall clock), for the
        loop to apply `user_wrench_delay_s` later; False if the ring was full (counted)."""
        return self.channels.user_wrench.push(sent_wall_ns, wrench_base)

    def drain_tick_history(self) -> np.ndarray:
        """Every tick record (loop_layout.TICK_WORDS words) the loop kept since the last call,
        oldest first (loop/tick_history.py)."""
        return self.channels.tick_history.drain()

    def request_recover(self) -> None:
        self._command[L.C_RECOVER] += 1
        self._write_command()

    def request_stop(self) -> None:
        self._command[L.C_STOP] += 1
        self._write_command()

    def request_resync(self) -> None:
        """A new reference stream begins (a restarted simulation): the loop brings the robot to
        rest if it is not, and follows the next samples from where it is."""
        self._command[L.C_RESYNC] += 1
        self._write_command()

    def snapshot(self) -> LoopSnapshot:
        """The loop's latest complete tick. Waits up to SNAPSHOT_STUCK_S for a write that stays
        in progress (a loop process descheduled mid-write on a loaded machine: 50 ms were seen
        to pass) before SlotReadError says the writer stopped."""
        out = np.zeros(L.STATE_WORDS)
        version = self.channels.state.read_into(out, timeout_s=SNAPSHOT_STUCK_S)
        return LoopSnapshot(version, out, L.state_fields(out))

    def text(self) -> dict[str, str]:
        return self.channels.read_text()

    def period_histogram(self) -> np.ndarray:
        return self.channels.period_histogram.copy()

    def close(self, timeout_s: float | None = None) -> bool:
        """Ask the loop to decelerate and finish, wait for it, release the shared memory.
        Returns True if the loop ended the motion itself (ramp to rest, motion_finished)."""
        finished = False
        if self._process.is_alive():
            self.request_stop()
            self._process.join(timeout_s if timeout_s is not None else
                               self.config.stop_timeout_s + 2.0)
        if self.channels is not None and not self._process.is_alive():
            finished = bool(self.snapshot().fields["finished"])
        self.terminated = self._process.is_alive()
        if self.terminated:
            self._process.terminate()
            self._process.join(2.0)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()
        self._release_shared_memory()
        return finished

    def _release_shared_memory(self) -> None:
        """Unlink the segment, always: its name is gone at once and its memory with the last
        mapping. Unmap it here once the channels' views are released; a view someone else still
        holds keeps the mapping until it is dropped, with a RuntimeWarning naming it."""
        shm, self._shm = self._shm, None
        if shm is None:
            return
        channels, self.channels = self.channels, None  # type: ignore[assignment]
        try:
            if channels is not None:
                channels.release()
            del channels
            shm.close()
        except BufferError as exc:
            self._still_mapped = shm  # closed when collected, once its holder let go
            warnings.warn(f"shared memory {shm.name} unlinked but still mapped: {exc}",
                          RuntimeWarning, stacklevel=3)
        finally:
            with contextlib.suppress(FileNotFoundError):  # already unlinked
                shm.unlink()
