"""MbsState from the test process, as mbs_sim offers it (best effort, keep last 1, deadline,
liveliness), for tests that want a known state on the screen rather than a running simulation.

``hold(state)`` sets what is published; a thread publishes it at ``rate_hz`` with a new step
each time (the mirror drops repeated steps) until ``pause()``; ``close()`` ends it all.
``hold_ee(position)`` also publishes the robot's end effector (``/franka/ee_pose``, robot base
frame) at the same rate.
"""

from __future__ import annotations

import threading
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile

from exucobot_bridge.model import SystemStateArrays
from exucobot_bridge.nodes.conversions import mbs_state_to_msg
from exucobot_bridge.nodes.session_topics import mbs_state_qos
from exucobot_interfaces.msg import MbsState


class StatePublisher:
    def __init__(self, topic: str = "/exucobot/mbs_state", rate_hz: float = 60.0) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("test_state_publisher", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.publisher = self.node.create_publisher(MbsState, topic, mbs_state_qos(rate_hz))
        self.ee_publisher = self.node.create_publisher(PoseStamped, "/franka/ee_pose",
                                                       QoSProfile(depth=10))
        self._ee: PoseStamped | None = None
        self.period_s = 1.0 / rate_hz
        self._lock = threading.Lock()
        self._state: SystemStateArrays | None = None
        self._publishing = False
        self.step = 0
        self.last_stamp_ns = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def hold(self, state: SystemStateArrays) -> int:
        """Publish ``state`` from now on; returns the first step it goes out with."""
        with self._lock:
            self._state = state
            self._publishing = True
            return self.step + 1

    def hold_ee(self, position_base_m: tuple[float, float, float]) -> None:
        msg = PoseStamped()
        msg.header.frame_id = "panda_link0"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = position_base_m
        msg.pose.orientation.w = 1.0
        with self._lock:
            self._ee = msg

    def pause(self) -> None:
        """Stop publishing (the writer stays alive: the mirror turns stale by its own timer)."""
        with self._lock:
            self._publishing = False

    def subscribers(self) -> int:
        return int(self.publisher.get_subscription_count())

    def _run(self) -> None:
        next_s = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                state = self._state if self._publishing else None
                if state is not None:
                    self.step += 1
                    self.last_stamp_ns = time.time_ns()
                    self.publisher.publish(mbs_state_to_msg(state, self.step,
                                                            self.last_stamp_ns, "mbs"))
                if self._ee is not None:
                    self.ee_publisher.publish(self._ee)
            self.executor.spin_once(timeout_sec=0.0)
            next_s += self.period_s
            time.sleep(max(0.0, next_s - time.monotonic()))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
