"""Subscriber process for the DDS tests: prints each received message, serialized, as base64.

Usage: python dds_echo.py <package>.msg.<Type> <topic> <count>
Exits 0 after <count> messages, 3 after 20 s without them.
"""

from __future__ import annotations

import base64
import importlib
import sys
import time

import rclpy
from rclpy.serialization import serialize_message

from exucobot_bridge.nodes.dds_transport import use_project_transport


def main() -> int:
    type_path, topic, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
    module_name, type_name = type_path.rsplit(".", 1)
    msg_type = getattr(importlib.import_module(module_name), type_name)
    use_project_transport()  # the nodes' transport (this may run in a namespace)
    rclpy.init()
    node = rclpy.create_node("dds_echo")
    received: list[bytes] = []
    node.create_subscription(msg_type, topic, lambda m: received.append(serialize_message(m)), 10)
    print("READY", flush=True)
    deadline = time.monotonic() + 20.0
    while len(received) < count and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    for data in received[:count]:
        print(base64.b64encode(data).decode(), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0 if len(received) >= count else 3


if __name__ == "__main__":
    sys.exit(main())
