"""The executor a node spins: rclpy's own, chosen by every node's `executor` parameter.

- `events`: `rclpy.experimental.EventsExecutor` (the same wheel). It is driven by the
  middleware's event callbacks and runs its loop in C++; it does not rebuild a wait set on every
  pass the way the Python executors do.
- `single_threaded`: `rclpy.executors.SingleThreadedExecutor`, the ROS 2 default.

Both run every callback of the node in the thread that spins; exceptions a callback raises come
out of `spin_once`, so `run_node` reports them the same way. `benchmarks/bench_executor.py`
measures both on each node's real workload side by side; the default follows from it
(BENCHMARKS.md).
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor

from exucobot_bridge.errors import ConfigError

EXECUTOR_PARAMETER = "executor"
"""Every node's string parameter: which executor spins it."""

EXECUTORS: dict[str, Callable[..., Executor]] = {
    "events": EventsExecutor,
    "single_threaded": SingleThreadedExecutor,
}

DEFAULT_EXECUTOR = "events"


ALL_EXECUTORS = tuple(EXECUTORS)

MESSAGE_INFO_EXECUTORS = ("single_threaded",)
"""The executors that call a subscription callback with its message info (reception and source
timestamps, the recorder's log and publish times). The events executor of rclpy 7.1.6 fails such a
callback with "SystemError: null argument to internal routine"."""


def make_executor(name: str, context: Context | None = None,
                  allowed: tuple[str, ...] = ALL_EXECUTORS) -> Executor:
    """A new executor of kind `name`, one of `allowed` (keys of EXECUTORS); another name raises
    ConfigError naming the parameter and the choices."""
    factory = EXECUTORS.get(name)
    if factory is None or name not in allowed:
        why = "is not an executor" if factory is None else "is not one this node can run on"
        raise ConfigError(f"parameter {EXECUTOR_PARAMETER}={name!r} {why}; choose one of "
                          f"{', '.join(sorted(allowed))}")
    return factory(context=context)
