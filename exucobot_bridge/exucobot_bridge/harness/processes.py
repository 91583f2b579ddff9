"""Start exucobot executables as real processes and observe their topics from the test."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

BIN = Path(sys.prefix) / "bin"


def default_config() -> Path:
    """config/haptic.yaml as installed (share/exucobot_bridge/config), else the source tree."""
    installed = Path(sys.prefix) / "share" / "exucobot_bridge" / "config" / "haptic.yaml"
    if installed.is_file():
        return installed
    return Path(__file__).resolve().parents[3] / "config" / "haptic.yaml"


@dataclass
class NodeProcess:
    name: str
    popen: subprocess.Popen
    log_path: Path

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 15.0) -> int:
        return stop_process(self.popen, sig, timeout_s)


def stop_process(popen: subprocess.Popen[Any], sig: int = signal.SIGINT,
                 timeout_s: float = 15.0) -> int:
    """Send `sig` to a running process, wait up to `timeout_s` for it to end, SIGKILL it if it
    does not; its exit code (negative: the signal that ended it)."""
    if popen.poll() is None:
        popen.send_signal(sig)
        try:
            popen.wait(timeout_s)
        except subprocess.TimeoutExpired:
            popen.kill()
            popen.wait()
    return popen.returncode


def command_line(executable: str, ros_args: tuple[str, ...] | list[str],
                 params_file: Path | str | None = "default") -> list[str]:
    """`BIN/executable --ros-args [--params-file FILE] ROS_ARGS...`; "default": the installed
    config/haptic.yaml, None: no params file."""
    args = [str(BIN / executable), "--ros-args"]
    if params_file == "default":
        params_file = default_config()
    if params_file is not None:
        args += ["--params-file", str(params_file)]
    return args + list(ros_args)


def start_node(executable: str, log_dir: Path, *ros_args: str,
               params_file: Path | str | None = "default") -> NodeProcess:
    args = command_line(executable, ros_args, params_file)
    log_path = log_dir / f"{executable}.log"
    out = log_path.open("w")
    popen = subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT, env=dict(os.environ))
    return NodeProcess(executable, popen, log_path)


def run_entry_point(executable: str, *ros_args: str,
                    params_file: Path | str | None = "default", timeout_s: float = 60.0) -> int:
    """Run an executable's console-script function (the one `BIN/executable` calls, looked up
    in the installed entry points) in this process with the command line `start_node` would
    give it; its exit code. For starts that end on their own (a refusal): the same code path
    as the process without the cost of a new interpreter importing rclpy, Exudyn and
    Pinocchio. One that does not end within `timeout_s` is stopped by SIGTERM (run_node's stop:
    exit 0). Output goes to this process's stdout/stderr (pytest's capfd takes it)."""
    from importlib.metadata import entry_points
    found = [e for e in entry_points(group="console_scripts") if e.name == executable]
    if len(found) != 1:
        raise LookupError(f"no console script {executable!r} installed (found {len(found)})")
    main = found[0].load()
    argv = command_line(executable, ros_args, params_file)
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    timer = threading.Timer(timeout_s, os.kill, (os.getpid(), signal.SIGTERM))
    previous_argv = sys.argv
    sys.argv = argv
    timer.start()
    try:
        code = main()
    finally:
        timer.cancel()
        timer.join()
        sys.argv = previous_argv
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    return int(code or 0)


@dataclass
class Recorded:
    stamp_s: float
    """Wall-clock time of receipt (time.time()), s."""
    msg: Any


RELIABLE_DEPTH = 1000
"""History of the observer's reliable subscriptions: a few seconds of the fastest topic, so a
busy observer falls behind without losing what it was sent."""
BEST_EFFORT_DEPTH = 1000
"""History of its best-effort subscriptions: 5 s of 200 Hz samples. With 100 (0.5 s), a
session under load was seen to miss its first 44 reference samples although the observer had
matched mbs_sim's publisher: likely a starved test process that did not take them in time."""


@dataclass
class Observer:
    """A node in the test process recording every message of the topics it is given."""

    topics: dict[str, type]
    best_effort: tuple[str, ...] = ()
    messages: dict[str, list[Recorded]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("test_observer", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._lock = threading.Lock()
        self._subscriptions: dict[str, Any] = {}
        for topic, msg_type in self.topics.items():
            self.messages[topic] = []
            qos = (QoSProfile(depth=BEST_EFFORT_DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT)
                   if topic in self.best_effort else QoSProfile(depth=RELIABLE_DEPTH))
            self._subscriptions[topic] = self.node.create_subscription(
                msg_type, topic, self._recorder(topic), qos)
        self._stop = threading.Event()
        self._to_unsubscribe: list[str] = []
        self.spin_error: BaseException | None = None
        """What ended the spin thread early (then nothing more is received); wait_for raises it."""
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _recorder(self, topic: str) -> Callable[[Any], None]:
        def record(msg: Any) -> None:
            with self._lock:
                self.messages[topic].append(Recorded(time.time(), msg))
        return record

    def _spin(self) -> None:
        try:
            while not self._stop.is_set():
                with self._lock:
                    topics, self._to_unsubscribe = self._to_unsubscribe, []
                for topic in topics:  # here, between two waits of the executor on them
                    sub = self._subscriptions.pop(topic, None)
                    if sub is not None:
                        self.node.destroy_subscription(sub)
                self.executor.spin_once(timeout_sec=0.05)
        except BaseException as exc:  # kept, and raised by wait_for
            self.spin_error = exc

    def matched_publishers(self, topic: str) -> int:
        """Publishers this observer's subscription of `topic` has matched, on its own (reader)
        side: only then does it receive what they send. (A publisher counts a subscription as
        matched earlier, and the graph shows it earlier still.)"""
        sub = self._subscriptions.get(topic)
        return int(sub.get_publisher_count()) if sub is not None else 0

    def unsubscribe(self, topic: str) -> None:
        """Stop receiving `topic` soon (the spin thread destroys the subscription between two
        waits); what was received stays in `get`."""
        with self._lock:
            self._to_unsubscribe.append(topic)

    def get(self, topic: str) -> list[Recorded]:
        with self._lock:
            return list(self.messages[topic])

    def wait_for(self, predicate: Callable[[], bool], timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return
            if self.spin_error is not None:
                raise RuntimeError(f"the observer stopped receiving while waiting for {what}: "
                                   f"{self.spin_error!r}") from self.spin_error
            time.sleep(0.05)
        raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@contextlib.contextmanager
def running(*procs: NodeProcess) -> Iterator[tuple[NodeProcess, ...]]:
    try:
        yield procs
    finally:
        for p in reversed(procs):
            p.stop()
