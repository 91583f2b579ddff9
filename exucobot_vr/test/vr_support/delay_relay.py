"""Republish MbsState after a fixed delay (the kernel here has no netem): test harness only.

    python delay_relay.py <in_topic> <out_topic> <delay_s> <state_rate_hz>

Runs on the simulation side; keeps the simulation's header stamp (so the VR side measures the
delay) and offers mbs_sim's QoS on the output.
"""

from __future__ import annotations

import collections
import os
import sys
import threading
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

from exucobot_bridge.nodes.dds_transport import use_project_transport
from exucobot_bridge.nodes.session_topics import mbs_state_qos
from exucobot_interfaces.msg import MbsState


def main() -> None:
    in_topic, out_topic, delay_s, rate_hz = (sys.argv[1], sys.argv[2], float(sys.argv[3]),
                                             float(sys.argv[4]))
    use_project_transport()  # the nodes' transport (this may run in a namespace)
    rclpy.init()
    node = rclpy.create_node("mbs_state_delay_relay")
    pub = node.create_publisher(MbsState, out_topic, mbs_state_qos(rate_hz))
    queue: collections.deque[tuple[float, MbsState]] = collections.deque()
    ready = threading.Condition()

    def on_state(msg: MbsState) -> None:
        with ready:
            queue.append((time.monotonic() + delay_s, msg))
            ready.notify()

    stop = threading.Event()

    def release() -> None:
        while not stop.is_set():
            with ready:
                while not queue and not stop.is_set():
                    ready.wait(0.1)
                if not queue:
                    continue
                due, msg = queue[0]
            if stop.wait(max(0.0, due - time.monotonic())):
                return
            with ready:
                queue.popleft()
            pub.publish(msg)

    node.create_subscription(MbsState, in_topic, on_state,
                             QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT))
    releaser = threading.Thread(target=release, daemon=True)
    releaser.start()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        stop.set()  # no publish races the shutdown
        releaser.join(2.0)
        rclpy.try_shutdown()
    # rclpy's interpreter exit can hang after a run like this (the two-machine run once waited
    # 60 s for one of its processes to end); nothing is left to flush
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
