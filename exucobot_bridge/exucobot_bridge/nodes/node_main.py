"""The common `main()` of exucobot nodes: init, spin, and a clean exit on SIGINT/SIGTERM."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from exucobot_bridge.errors import ExucobotBridgeError


def interrupted(exc: BaseException) -> bool:
    """True if a KeyboardInterrupt is anywhere in the exception's cause/context chain."""
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            return True
        seen = seen.__cause__ or seen.__context__
    return False


def run_node(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """Create the node, spin it until shutdown; exit 0 on SIGINT/SIGTERM, 2 on invalid config.

    DDS discovery is limited to this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) unless
    the environment sets it.

    A node whose constructor raises ValueError or an rclpy ParameterException (an invalid
    parameter or value type; the message names it) is reported on stderr and the process exits 2
    without a traceback.
    """
    # discovery stays on this machine unless the user asks for more (two-PC setup: README)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init(args=args if args is not None else sys.argv)
    node: Node | None = None
    try:
        node = make_node()
        rclpy.spin(node)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except (ValueError, ParameterException, ExucobotBridgeError) as exc:
        if node is not None and not rclpy.ok():
            return 0  # see below
        print(f"refusing to start: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:
        # SIGINT/SIGTERM shut the context down and raise KeyboardInterrupt wherever Python is;
        # inside a pybind11 call (a message conversion, an Exudyn step) it surfaces as another
        # error, sometimes before the context is down. That is a clean stop, not a failure.
        if node is not None and (not rclpy.ok() or interrupted(exc)):
            return 0
        raise
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if callable(close):
                close()
            node.destroy_node()
        rclpy.try_shutdown()
