"""A load for the recorder: numbered PoseStamped at ~1 kHz and WrenchStamped at ~250 Hz.

Each message carries its sequence number in header.frame_id, so a test can tell whether every
one of them reached the recording; reliable, keep all, so nothing is lost on this side. Starts
when a subscriber is matched on both topics, publishes for --duration seconds, waits until the
readers acknowledged everything, prints `published pose=N wrench=M`, then idles until SIGINT.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile
from rclpy.signals import SignalHandlerOptions

from exucobot_bridge.nodes.dds_transport import use_project_transport


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--subscribers", type=int, default=1)
    parser.add_argument("--pose-topic", default="/load/pose")
    parser.add_argument("--wrench-topic", default="/load/wrench")
    parser.add_argument("--frame", default="",
                        help="header.frame_id of every message (and a robot-like pose at rest) "
                             "instead of the sequence numbers")
    args = parser.parse_args()
    use_project_transport()  # the nodes' transport (this may run in a namespace)
    # SIGINT and SIGTERM raise KeyboardInterrupt, set here, not inherited: a process started
    # from a background job (a CI runner, `make test &`) inherits SIGINT *ignored*, and this one
    # then slept on through the test's SIGINT until it was killed 15 s later (twice per suite).
    # rclpy's own handlers would only shut the context down, which this loop never looks at.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("sequenced_publisher")
    # reliable, keep all: the writer never drops a sample its reader has not acknowledged, so a
    # message missing from the recording is the recorder's loss, not this load's history (with
    # keep-last 100 a recorder stalled for 100 ms under load lost 28 of 4997 here)
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1)
    pose_pub = node.create_publisher(PoseStamped, args.pose_topic, qos)
    wrench_pub = node.create_publisher(WrenchStamped, args.wrench_topic, qos)
    try:
        deadline = time.monotonic() + 60.0
        while (pose_pub.get_subscription_count() < args.subscribers
               or wrench_pub.get_subscription_count() < args.subscribers):
            if time.monotonic() > deadline:
                print("no subscriber matched in 60 s", flush=True)
                return 1
            time.sleep(0.05)
        time.sleep(0.5)  # the subscriber's reader is matched both ways
        print("publishing", flush=True)
        pose, wrench = PoseStamped(), WrenchStamped()
        if args.frame:  # the mock Panda's ready pose, flange down
            pose.pose.position.x, pose.pose.position.z = 0.3069, 0.5303
            pose.pose.orientation.x, pose.pose.orientation.w = 1.0, 0.0
        n_pose = n_wrench = 0
        start = time.monotonic()
        while time.monotonic() - start < args.duration:
            stamp = divmod(time.time_ns(), 1_000_000_000)
            pose.header.stamp.sec, pose.header.stamp.nanosec = stamp
            pose.header.frame_id = args.frame or str(n_pose)
            pose_pub.publish(pose)
            n_pose += 1
            if n_pose % 4 == 0:
                wrench.header.stamp = pose.header.stamp
                wrench.header.frame_id = args.frame or str(n_wrench)
                wrench_pub.publish(wrench)
                n_wrench += 1
            target = start + n_pose * 1e-3
            pause = target - time.monotonic()
            if pause > 0:
                time.sleep(pause)
        # every message acknowledged by the (reliable) readers before saying so: a test stops
        # this process only then, so nothing is left unsent in its history
        for pub, name in ((pose_pub, "pose"), (wrench_pub, "wrench")):
            if not pub.wait_for_all_acked(Duration(seconds=120)):
                print(f"not acknowledged: {name} after 120 s", flush=True)
                return 1
        print(f"published pose={n_pose} wrench={n_wrench}", flush=True)
        while True:
            time.sleep(0.1)
    except KeyboardInterrupt:
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
