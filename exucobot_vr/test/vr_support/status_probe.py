"""Record /franka/status (the robot loop's statistics) until SIGINT; write JSON. Harness only.

    python status_probe.py <out.json>
"""

from __future__ import annotations

import json
import os
import sys
import time

import rclpy

from exucobot_bridge.nodes.dds_transport import use_project_transport
from exucobot_interfaces.msg import StreamerStatus

FIELDS = ("underruns", "late_samples", "dropped_samples", "rejected_samples", "loop_overruns",
          "loop_period_mean", "loop_period_p99", "loop_period_max", "robot_mode", "last_error",
          "buffer_fill", "state", "reference_arrival_gap_max")


def main() -> None:
    use_project_transport()  # the nodes' transport (this may run in a namespace)
    rclpy.init()
    node = rclpy.create_node("status_probe")
    rows: list[dict[str, object]] = []

    def on_status(msg: StreamerStatus) -> None:
        rows.append({"t": time.time(), **{f: getattr(msg, f) for f in FIELDS}})

    node.create_subscription(StreamerStatus, "/franka/status", on_status, 10)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        with open(sys.argv[1], "w") as f:
            json.dump(rows, f)
        rclpy.try_shutdown()
    # rclpy's interpreter exit can hang after a run like this (the two-machine run once waited
    # 60 s for one of its processes to end); the JSON is written and closed
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
