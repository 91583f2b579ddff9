"""A ROS 2 participant on Fast DDS's default transports (shared memory included), publishing
until it is killed: the shared-memory files a SIGKILL leaves behind, for test_shm_cleanup.py.
Usage: shm_participant.py TOPIC"""

from __future__ import annotations

import os
import sys

os.environ.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)  # not the project's UDPv4-only profile

import rclpy
from rclpy.node import Node
from std_msgs.msg import String

rclpy.init()
node = Node("shm_participant")
publisher = node.create_publisher(String, sys.argv[1], 10)
node.create_subscription(String, sys.argv[1], lambda _msg: None, 10)
print("ready", flush=True)
while True:
    publisher.publish(String(data="x"))
    rclpy.spin_once(node, timeout_sec=0.05)
