"""effort_replay: republish a recorded wrench topic with its recorded timing.

Reads an MCAP (recorded by `recorder`, or anything in the ros2 profile), takes one wrench topic
and publishes it again: into the mock Panda's user-wrench input (default /franka/user_wrench) or,
remapped, straight into mbs_sim. Header stamps are set to each message's due time on this
machine's wall clock (the frame is kept): the recorded timing, not the moment the replayer got to
send it, so a consumer that plays by stamp (the bridge's user-wrench playout, which applies each
wrench `user_wrench_delay_s` after its stamp) reproduces the recorded shape when this process is
scheduled late by less than that delay. The timing summary logged at the end says how late.
Conversion: /franka/external_wrench is the wrench the robot reports (Franka's O_F_ext_hat_K
convention, which the bridge keeps), the mock's user input is the wrench the user applies, so the
default is `sign` -1 after subtracting the mean of the first `zero_from_first_s` (the sensor offset,
as mbs_sim's calibration does). For a replay straight into mbs_sim use sign 1, zero_from_first_s 0.
Timing: the publishers' send times of the recording, scaled by `rate`, optionally looped, after an
optional trigger (`start_after_topic`: the first message on that topic) and `delay_s`.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from exucobot_bridge.analysis.timing_errors import TimingErrors
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.nodes.node_main import run_node
from exucobot_bridge.nodes.recorder import message_class
from exucobot_bridge.nodes.session_topics import USER_WRENCH_OUTPUT_QOS
from exucobot_bridge.recording.errors import RecordingError
from exucobot_bridge.recording.replay_schedule import ReplayConfig, ReplaySchedule, plan_replay
from exucobot_bridge.recording.session_reader import (
    ScanResult,
    iter_recording,
    require_topic,
)

WRENCH_SCHEMA = "geometry_msgs/msg/WrenchStamped"
"""The type the replayed topic must have in the recording."""
ACK_TIMEOUT_S = 10.0
"""How long a replay that ends by itself waits for its subscribers to acknowledge the last
wrenches (the writer's history holds 10 s of them, session_topics.USER_WRENCH_OUTPUT_QOS)."""
MATCH_SETTLE_S = 0.25
"""After waiting for subscriptions: the publisher sees a match before the subscriber's side has
matched it, and what is sent in between can be lost."""


def load_wrenches(path: Path, topic: str, allow_truncated: bool) -> tuple[ReplaySchedule, Any]:
    """Read and check the wrench topic of a recording; errors name what is missing or broken."""
    scan = ScanResult(path)
    messages = list(iter_recording(path, [topic], allow_truncated=allow_truncated, scan=scan))
    require_topic(scan, topic, WRENCH_SCHEMA)
    if not messages:
        raise RecordingError(f"{path}: topic {topic} has no messages")
    decoded = []
    for i, m in enumerate(messages):
        try:
            decoded.append(deserialize_message(m.data, WrenchStamped))
        except Exception as exc:
            raise RecordingError(f"{path}: message {i} of {topic} does not decode as "
                                 f"{WRENCH_SCHEMA}: {exc}") from exc
    return messages, decoded


def _wrench_array(msg: WrenchStamped) -> np.ndarray:
    f, t = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def convert_wrenches(wrenches: list[WrenchStamped], sign: float, zero_from_first_s: float) -> None:
    """In place: w <- sign * (w - mean of the wrenches of the first `zero_from_first_s`)."""
    values = np.array([_wrench_array(w) for w in wrenches])
    offset = np.zeros(6)
    if zero_from_first_s > 0.0:
        t = np.array([w.header.stamp.sec + w.header.stamp.nanosec * 1e-9 for w in wrenches])
        first = t <= t[0] + zero_from_first_s
        offset = values[first].mean(axis=0)
    out = sign * (values - offset)
    for w, v in zip(wrenches, out, strict=True):
        f, q = w.wrench.force, w.wrench.torque
        f.x, f.y, f.z, q.x, q.y, q.z = (float(x) for x in v)


class EffortReplay(Node):
    def __init__(self) -> None:
        super().__init__("effort_replay")
        source = str(self.declare_parameter("input", "").value)
        self.topic = str(self.declare_parameter("topic", "/franka/external_wrench").value)
        output = str(self.declare_parameter("output_topic", "/franka/user_wrench").value)
        config = ReplayConfig(
            rate=float(self.declare_parameter("rate", 1.0).value),
            start_offset_s=float(self.declare_parameter("start_offset_s", 0.0).value),
            loop=bool(self.declare_parameter("loop", False).value))
        self.trigger = str(self.declare_parameter("start_after_topic", "").value)
        self.delay_s = float(self.declare_parameter("delay_s", 0.0).value)
        self.wait_for_subscribers = int(self.declare_parameter("wait_for_subscribers", 0).value)
        self.exit_when_done = bool(self.declare_parameter("exit_when_done", True).value)
        allow_truncated = bool(self.declare_parameter("allow_truncated", False).value)
        sign = float(self.declare_parameter("sign", -1.0).value)
        zero_s = float(self.declare_parameter("zero_from_first_s", 0.5).value)
        if sign not in (-1.0, 1.0):
            raise ConfigError(f"sign must be 1 or -1, got {sign}")
        if not (np.isfinite(zero_s) and zero_s >= 0.0):
            raise ConfigError(f"zero_from_first_s must be >= 0, got {zero_s}")
        if not source:
            raise ConfigError("parameter input: the MCAP file to replay is not set "
                              "(-p input:=session.mcap)")
        if not (np.isfinite(self.delay_s) and self.delay_s >= 0.0):
            raise ConfigError(f"delay_s must be >= 0, got {self.delay_s}")
        if self.wait_for_subscribers < 0:
            raise ConfigError(f"wait_for_subscribers must be >= 0, got "
                              f"{self.wait_for_subscribers}")
        self.path = Path(source).expanduser()
        try:
            messages, decoded = load_wrenches(self.path, self.topic, allow_truncated)
            self.schedule = plan_replay(messages, config)
        except RecordingError as exc:
            raise ConfigError(str(exc)) from exc
        convert_wrenches(decoded, sign, zero_s)
        by_id = {id(m): d for m, d in zip(messages, decoded, strict=True)}
        self.wrenches = [by_id[id(m)] for m in self.schedule.messages]
        self.config = config
        self.pub = self.create_publisher(WrenchStamped, output, USER_WRENCH_OUTPUT_QOS)
        self.errors = TimingErrors()  # bounded: a looping replay runs for hours
        self.sent = 0
        self._started = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._play, name="effort-replay", daemon=True)
        self._trigger_sub: Any = None
        if self.trigger:
            self.create_timer(0.1, self._arm_trigger)
        else:
            self._started.set()
        self.create_timer(0.1, self._check_done)
        self._thread.start()
        n, span = len(self.wrenches), float(self.schedule.due_s[-1])
        self.get_logger().info(
            f"replaying {n} messages ({span:.2f} s) of {self.topic} from {self.path} on {output}"
            f" at rate {config.rate}{', looped' if config.loop else ''}"
            + (f", after the first message on {self.trigger}" if self.trigger else "")
            + (f", once {self.wait_for_subscribers} subscription(s) matched"
               if self.wait_for_subscribers else ""))

    def _arm_trigger(self) -> None:
        """Subscribe to the trigger topic once it exists; drop the subscription once it fired
        (the trigger may be a 200 Hz stream this process would otherwise keep taking, in
        competition with the thread that plays the wrenches on time)."""
        if self._started.is_set():
            if self._trigger_sub is not None:
                self.destroy_subscription(self._trigger_sub)
                self._trigger_sub = None
            return
        if self._trigger_sub is not None:
            return
        types = dict(self.get_topic_names_and_types()).get(self.trigger)
        if not types:
            return
        self._trigger_sub = self.create_subscription(
            message_class(types[0]), self.trigger, lambda _data: self._started.set(),
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)

    def _play(self) -> None:
        while not self._started.wait(0.05):
            if self._stop.is_set():
                return
        if self._stop.wait(self.delay_s):
            return
        if self.pub.get_subscription_count() < self.wait_for_subscribers:
            self.get_logger().info(f"waiting for {self.wait_for_subscribers} matched "
                                   f"subscription(s) on {self.pub.topic_name}")
            while self.pub.get_subscription_count() < self.wait_for_subscribers:
                if self._stop.wait(0.05):
                    return
            if self._stop.wait(MATCH_SETTLE_S):
                return
        schedule = self.schedule
        start = time.monotonic()
        start_wall_ns = time.time_ns()
        passes = 0
        while not self._stop.is_set():
            for i, wrench in enumerate(self.wrenches):
                due_s = schedule.send_time_s(passes, i)
                target = start + due_s
                wait = target - time.monotonic()
                if wait > 0 and self._stop.wait(wait):
                    return
                due_ns = start_wall_ns + round(due_s * 1e9)
                wrench.header.stamp.sec, wrench.header.stamp.nanosec = divmod(due_ns, 10**9)
                self.pub.publish(wrench)
                self.errors.add(time.monotonic() - target)
                self.sent += 1
            passes += 1
            if not self.config.loop:
                return
            wait = start + schedule.send_time_s(passes, 0) - time.monotonic()
            if wait > 0 and self._stop.wait(wait):
                return

    def timing_summary(self) -> str:
        errors = self.errors
        if not errors.count:
            return "replayed 0 messages"
        p50, p99 = errors.percentile_s(50.0) * 1e3, errors.percentile_s(99.0) * 1e3
        worst = errors.largest_s * 1e3
        return (f"replayed {self.sent} messages; timing error p50 {p50:.2f} ms, p99 {p99:.2f} ms,"
                f" max {worst:.2f} ms")

    def _check_done(self) -> None:
        if self.exit_when_done and self._started.is_set() and not self._thread.is_alive():
            # every subscriber has acknowledged what was sent before the writer goes: a reader
            # that lagged behind would otherwise lose the end of the replay with it
            if not self.pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S)):
                self.get_logger().warning(
                    f"not every subscriber acknowledged the replay within {ACK_TIMEOUT_S:g} s; "
                    "exiting anyway")
            self.get_logger().info(self.timing_summary())
            rclpy.try_shutdown()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        if self.errors.count and not self._thread.is_alive():
            print(f"[effort_replay] {self.timing_summary()}", file=sys.stderr, flush=True)


def main(args: list[str] | None = None) -> int:
    return run_node(EffortReplay, args)


if __name__ == "__main__":
    sys.exit(main())
