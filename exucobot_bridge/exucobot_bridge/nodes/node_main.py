"""The common `main()` of exucobot nodes: init, spin, and a clean exit on SIGINT/SIGTERM."""

from __future__ import annotations

import signal
import sys
import threading
import traceback
from collections.abc import Callable
from types import FrameType
from typing import Protocol, runtime_checkable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from exucobot_bridge.errors import ConfigError, ExucobotBridgeError
from exucobot_bridge.nodes.dds_transport import use_project_transport
from exucobot_bridge.nodes.executors import (
    ALL_EXECUTORS,
    DEFAULT_EXECUTOR,
    EXECUTOR_PARAMETER,
    make_executor,
)
from exucobot_bridge.nodes.params import check_parameters

# how often the spin loop looks at the stop request (the longest a SIGINT waits to be seen)
STOP_POLL_S = 0.05


@runtime_checkable
class StartsAfterChecks(Protocol):
    """A node that opens what outlives it (the recorder's file, the bridge's robot connection)
    only once run_node has accepted its parameters: `start()` runs after the executor and
    parameter checks, so a refused start leaves nothing behind and never reaches the robot. It
    may raise ConfigError or another ExucobotBridgeError (a refusal, exit 2)."""

    def start(self) -> None: ...


class StopRequest:
    """SIGINT/SIGTERM handlers that only record the request; they never raise.

    rclpy's own handlers make Python raise KeyboardInterrupt wherever the main thread is. Inside a
    pybind11 call (rclpy's message take, an Exudyn step) pybind11 swallows that exception and
    raises "Unable to convert call argument" instead, with the interrupt lost from the chain, so
    a clean stop looked like a crash in CI. These handlers raise nothing: the spin loop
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


def run_node(make_node: Callable[[], Node], args: list[str] | None = None,
             default_executor: str = DEFAULT_EXECUTOR,
             executors: tuple[str, ...] = ALL_EXECUTORS) -> int:
    """Create the node, spin it until shutdown; exit 0 on SIGINT/SIGTERM, 2 on invalid config,
    1 on a crash.

    DDS runs on the project's transport (`nodes/dds_transport.py`): UDPv4 bound to loopback,
    plus the link `EXUCOBOT_DDS_INTERFACES` names in the two-PC setup; a bad transport setting
    is refused like an invalid parameter (exit 2).

    A node whose constructor raises ValueError or an rclpy ParameterException (an invalid
    parameter or value type; the message names it) is reported on stderr as "refusing to start"
    and the process exits 2 without a traceback. Any exception a callback raises at run time is
    a crash, whatever its type: it is logged with its traceback through the node's logger, the
    node is closed as on a stop (the bridge ramps the robot to rest) and the process exits 1.
    A signal during the constructor (connecting to the robot, building the model) is acted on
    once the constructor returns: the node then closes without spinning.

    The node spins the executor its `executor` parameter names (`nodes/executors.py`: `events`
    or `single_threaded`; default `default_executor`); a name not in `executors` (those the
    node can run on) refuses to start (exit 2).

    A parameter given in a params file or by `-p` that the node does not declare is named in a
    warning (with the closest declared name); with `-p strict_parameters:=true` the node
    refuses to start on it (exit 2).
    """
    try:
        transport = use_project_transport()
    except ConfigError as exc:
        print(f"refusing to start: {exc}", file=sys.stderr)
        return 2
    stop = StopRequest()
    stop.install()
    try:
        rclpy.init(args=args if args is not None else sys.argv,
                   signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as exc:  # e.g. a malformed `-p name:=value` override (rcl names it)
        print(f"refusing to start: the ROS arguments are invalid: {exc}", file=sys.stderr)
        return 2
    try:
        node = _construct(make_node)
    except BaseException:
        rclpy.try_shutdown()
        raise
    if isinstance(node, int):
        rclpy.try_shutdown()
        return node
    code = 0
    node.get_logger().info(transport.describe())
    try:
        executor = make_executor(str(node.declare_parameter(
            EXECUTOR_PARAMETER, default_executor).value), allowed=executors)
        for problem in check_parameters(node):
            node.get_logger().warning(problem)
        if isinstance(node, StartsAfterChecks):
            node.start()
    except (ValueError, ParameterException, ExucobotBridgeError) as exc:
        # a bad executor, strict_parameters or what start() opens (a robot that does not
        # connect): refuse, after closing what the node started
        print(f"refusing to start: {exc}", file=sys.stderr)
        _close(node, None)
        rclpy.try_shutdown()
        return 2
    try:
        executor.add_node(node)
        code = _spin(node, executor, stop)
    finally:
        code = max(code, _close(node, executor))
        rclpy.try_shutdown()
    return code


def _stopping(stop: StopRequest) -> bool:
    return stop.event.is_set() or not rclpy.ok()


def _construct(make_node: Callable[[], Node]) -> Node | int:
    """The node, or the exit code of a constructor that did not make one (0: stopped, 2:
    refused on invalid input). Any other constructor error propagates (a traceback, exit 1)."""
    try:
        return make_node()
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except (ValueError, ParameterException, ExucobotBridgeError) as exc:
        print(f"refusing to start: {exc}", file=sys.stderr)
        return 2


def _spin(node: Node, executor: Executor, stop: StopRequest) -> int:
    """Spin until a stop (0) or until a callback raises (1, logged as a crash)."""
    try:
        while rclpy.ok() and not stop.event.is_set():
            executor.spin_once(timeout_sec=STOP_POLL_S)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0  # raised by node code on a stop, or the context shut down under the executor
    except Exception as exc:
        if _stopping(stop):
            return 0  # an error raised while the context goes down is part of the stop
        node.get_logger().fatal(f"crashed: {type(exc).__name__} raised in a callback; closing "
                                f"the node as on a stop\n{traceback.format_exc()}")
        return 1


def _close(node: Node, executor: Executor | None) -> int:
    """Shut the executor down (if one was made), run the node's close() (the bridge's stop
    ramp), destroy it; 1 if any of these raised (logged with its traceback), else 0."""
    code = 0
    shutdown = None if executor is None else (lambda: executor.shutdown(timeout_sec=1.0))
    for what, step in (("executor shutdown", shutdown),
                       ("close()", getattr(node, "close", None)),
                       ("destroy_node()", node.destroy_node)):
        if not callable(step):
            continue
        try:
            step()
        except Exception:
            code = 1
            print(f"[{node.get_name()}] {what} failed:\n{traceback.format_exc()}",
                  file=sys.stderr, flush=True)
    return code
