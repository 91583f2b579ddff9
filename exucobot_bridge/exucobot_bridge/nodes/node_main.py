"""The common `main()` of exucobot nodes: init, spin, and a clean exit on SIGINT/SIGTERM."""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable
from types import FrameType

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from exucobot_bridge.errors import ExucobotBridgeError

# how often the spin loop looks at the stop request (the longest a SIGINT waits to be seen)
STOP_POLL_S = 0.05


class StopRequest:
    """SIGINT/SIGTERM handlers that only record the request; they never raise.

    rclpy's own handlers make Python raise KeyboardInterrupt wherever the main thread is. Inside a
    pybind11 call (rclpy's message take, an Exudyn step) pybind11 swallows that exception and
    raises "Unable to convert call argument" instead, with the interrupt lost from the chain, so
    a clean stop looked like a crash (CI, 2026-12-13). These handlers raise nothing: the spin loop
    sees the request between callbacks and returns, then the node closes (the recorder finishes
    its file, the bridge ramps the robot to rest). A further signal while it closes — Ctrl-C
    twice, or a launcher sending SIGINT then SIGTERM — must not cut that short: it is reported
    on stderr and otherwise ignored (SIGKILL still ends the process).
    """

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signal_name = ""

    def install(self) -> None:
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        name = signal.Signals(signum).name
        if self.event.is_set():
            print(f"{name}: already stopping on {self.signal_name}, finishing cleanly first",
                  file=sys.stderr, flush=True)
            return
        self.signal_name = name
        self.event.set()


def run_node(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """Create the node, spin it until shutdown; exit 0 on SIGINT/SIGTERM, 2 on invalid config.

    DDS discovery is limited to this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) unless
    the environment sets it.

    A node whose constructor raises ValueError or an rclpy ParameterException (an invalid
    parameter or value type; the message names it) is reported on stderr and the process exits 2
    without a traceback. A signal during the constructor (connecting to the robot, building the
    model) is acted on once the constructor returns: the node then closes without spinning.
    """
    # discovery stays on this machine unless the user asks for more (two-PC setup: README)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    stop = StopRequest()
    stop.install()
    try:
        rclpy.init(args=args if args is not None else sys.argv,
                   signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as exc:  # e.g. a malformed `-p name:=value` override (rcl names it)
        print(f"refusing to start: the ROS arguments are invalid: {exc}", file=sys.stderr)
        return 2
    node: Node | None = None
    executor: SingleThreadedExecutor | None = None
    try:
        node = make_node()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not stop.event.is_set():
            executor.spin_once(timeout_sec=STOP_POLL_S)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0  # raised by node code on a stop, or the context shut down under the executor
    except (ValueError, ParameterException, ExucobotBridgeError) as exc:
        if node is not None and (stop.event.is_set() or not rclpy.ok()):
            return 0  # see below
        print(f"refusing to start: {exc}", file=sys.stderr)
        return 2
    except Exception:
        # an error raised while the node stops or the context goes down is part of the stop,
        # not a failure
        if node is not None and (stop.event.is_set() or not rclpy.ok()):
            return 0
        raise
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            close = getattr(node, "close", None)
            if callable(close):
                close()
            node.destroy_node()
        rclpy.try_shutdown()
