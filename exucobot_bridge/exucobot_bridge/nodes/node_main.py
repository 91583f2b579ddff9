"""The common `main()` of exucobot nodes: init, spin, and a clean exit on SIGINT/SIGTERM."""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def run_node(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """Create the node, spin it until shutdown; exit 0 on SIGINT/SIGTERM, 2 on invalid config.

    A node whose constructor raises ValueError (an invalid parameter; the message names it) is
    reported on stderr and the process exits 2 without a traceback.
    """
    rclpy.init(args=args if args is not None else sys.argv)
    node: Node | None = None
    try:
        node = make_node()
        rclpy.spin(node)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except ValueError as exc:
        print(f"refusing to start: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if callable(close):
                close()
            node.destroy_node()
        rclpy.try_shutdown()
