"""mbs_sim: an Exudyn model in real time, pushed by the measured wrench, streaming its UIP.

Waits for the robot's start pose (/franka/ee_pose) and a calibrated effort filter (while the
robot is untouched), then every 1/sample_rate_hz advances the model to real time, publishes the
UIP motion mapped into the robot base frame as ReferenceSample, and MbsState at state_rate_hz.
Pauses while the robot reports an error and re-synchronises its start pose after recovery.
`wait_for_subscribers` N > 0: the first start also waits until N subscriptions matched the
reference topic (the bridge, a recorder, an observer), so they get the stream from sample 1.
"""

from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import LivelinessPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from exucobot_bridge.effort import EffortFilter, EffortFilterConfig
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.frames.mbs_base_mapping import MbsBaseMapping
from exucobot_bridge.model import InteractiveModel, ModelConfig
from exucobot_bridge.model.signature import model_signature
from exucobot_bridge.nodes import conversions as conv
from exucobot_bridge.nodes.node_main import run_node
from exucobot_bridge.nodes.params import declare_config, declare_str_list
from exucobot_bridge.simulation.realtime_pacer import RealtimePacer
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_interfaces.msg import MbsState, StreamerStatus
from exucobot_interfaces.msg import ReferenceSample as ReferenceSampleMsg

REFERENCE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
STATE_QOS = QoSProfile(depth=10)
SUBSCRIBERS_SETTLE_S = 0.25
MBS_STATE_LEASE_S = 0.5
MBS_STATE_LIFESPAN_S = 0.1


def mbs_state_qos(state_rate_hz: float) -> QoSProfile:
    """MbsState offered QoS (exucobot_vr/nodes/state_qos.py requests a compatible one): best
    effort, keep last 1; deadline 2 state periods, liveliness AUTOMATIC with a 0.5 s lease (the
    VR side requests >= both); lifespan 0.1 s, so an old state is never delivered."""
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                      deadline=Duration(nanoseconds=int(2e9 / state_rate_hz)),
                      liveliness=LivelinessPolicy.AUTOMATIC,
                      liveliness_lease_duration=Duration(nanoseconds=int(MBS_STATE_LEASE_S * 1e9)),
                      lifespan=Duration(nanoseconds=int(MBS_STATE_LIFESPAN_S * 1e9)))


def parse_model_params(items: list[str]) -> dict[str, float]:
    """["length_m=0.5", ...] -> {"length_m": 0.5}; a malformed entry raises ConfigError."""
    params: dict[str, float] = {}
    for item in items:
        key, sep, value = item.partition("=")
        try:
            if not sep or not key.strip():
                raise ValueError
            params[key.strip()] = float(value)
        except ValueError as exc:
            raise ConfigError(f"parameter model_params entry {item!r} must be 'name=number'") \
                from exc
    return params


class MbsSim(Node):
    def __init__(self) -> None:
        super().__init__("mbs_sim")
        model_name = self.declare_parameter("model", "pendulum").value
        model_params = parse_model_params(declare_str_list(self, "model_params", []))
        self.sample_rate_hz = float(self.declare_parameter("sample_rate_hz", 200.0).value)
        self.state_rate_hz = float(self.declare_parameter("state_rate_hz", 60.0).value)
        self.base_frame = self.declare_parameter("base_frame", "panda_link0").value
        self.mbs_frame = self.declare_parameter("mbs_frame", "mbs").value
        self.start_pose_timeout_s = float(
            self.declare_parameter("start_pose_timeout_s", 10.0).value)
        self.wait_for_subscribers = int(self.declare_parameter("wait_for_subscribers", 0).value)
        if not 0 <= self.wait_for_subscribers <= 100:
            raise ConfigError(f"parameter wait_for_subscribers={self.wait_for_subscribers} must "
                              "be in [0, 100]")
        self._subscribers_matched_ns: int | None = None
        for name, value, high in (("sample_rate_hz", self.sample_rate_hz, 1000.0),
                                  ("state_rate_hz", self.state_rate_hz, 1000.0),
                                  ("start_pose_timeout_s", self.start_pose_timeout_s, 3600.0)):
            if not 0.0 < value <= high:
                raise ConfigError(f"parameter {name}={value} must be in (0, {high}]")
        locked = tuple(declare_str_list(self, "locked_axes", []))
        model_config = declare_config(self, "model_config", ModelConfig,
                                      overrides={"locked_axes": locked})
        effort_config = declare_config(self, "effort", EffortFilterConfig)
        try:
            self.model = InteractiveModel.load(model_name, model_params, model_config)
            self.model_signature = model_signature(str(model_name), model_params)
        except Exception as exc:  # ModelLoadError / ModelBuildError name the model
            raise ConfigError(f"parameter model={model_name!r}: {exc}") from exc
        self.effort = EffortFilter(effort_config)
        self.pacer = RealtimePacer(time.monotonic_ns)
        self.mapping: MbsBaseMapping | None = None
        self._latest_pose: np.ndarray | None = None
        self._sequence = 0
        self._last_sample_sim_s = 0.0
        self._next_state_pub_s = 0.0
        self._paused_reason: str | None = None
        self._robot_mode = ""
        self._started_ns = time.monotonic_ns()
        self._waiting_logged_s = 0.0
        self.rejected_wrenches = 0
        self._reject_logged: dict[str, float] = {}
        self.behind_reports = 0
        self._compute_s = 0.0
        self._cpu_s = 0.0
        self._advanced_s = 0.0
        self._ref_pub = self.create_publisher(ReferenceSampleMsg, "/exucobot/reference",
                                              REFERENCE_QOS)
        self._state_pub = self.create_publisher(MbsState, "/exucobot/mbs_state",
                                                mbs_state_qos(self.state_rate_hz))
        self._pose_sub = None
        self._listen_for_start_pose()
        self.create_subscription(WrenchStamped, "/franka/external_wrench", self._on_wrench,
                                 STATE_QOS)
        self.create_subscription(StreamerStatus, "/franka/status", self._on_status, STATE_QOS)
        self.create_service(Trigger, "/mbs_sim/recalibrate", self._on_recalibrate)
        self.create_timer(1.0 / self.sample_rate_hz, self._on_sample_timer)
        self.get_logger().info(
            f"model '{self.model.name}' built ({self.model.build_info.initial_state}); waiting "
            f"for the start pose on /franka/ee_pose and {effort_config.calibration_samples} "
            "untouched wrench samples for calibration")

    # ------------------------------------------------------------------------------ inputs
    def _listen_for_start_pose(self) -> None:
        """Subscribe the pose only while a start pose is needed (it comes at up to 1 kHz)."""
        self._latest_pose = None
        if self._pose_sub is None:
            self._pose_sub = self.create_subscription(PoseStamped, "/franka/ee_pose",
                                                      self._on_pose, STATE_QOS)

    def _on_pose(self, msg: PoseStamped) -> None:
        if msg.header.frame_id != self.base_frame:
            self.get_logger().warn(f"pose in frame '{msg.header.frame_id}', expected "
                                   f"'{self.base_frame}': ignored", throttle_duration_sec=2.0)
            return
        p = msg.pose.position
        self._latest_pose = np.array([p.x, p.y, p.z])

    def _on_wrench(self, msg: WrenchStamped) -> None:
        if msg.header.frame_id != self.base_frame:
            self.rejected_wrenches += 1
            self.get_logger().warn(f"wrench in frame '{msg.header.frame_id}', expected "
                                   f"'{self.base_frame}': ignored", throttle_duration_sec=2.0)
            return
        w = conv.wrench_from_msg(msg)
        result = self.effort.update(w[:3], w[3:], time.time_ns())
        if not result.accepted:
            self.rejected_wrenches += 1
            now = time.monotonic()
            if now - self._reject_logged.get(str(result.reason), -1e9) > 1.0:  # per reason
                self._reject_logged[str(result.reason)] = now
                self.get_logger().warn(f"wrench rejected ({result.reason}): {result.detail} "
                                       f"({self.rejected_wrenches} rejected so far)")

    def _on_status(self, msg: StreamerStatus) -> None:
        mode, self._robot_mode = self._robot_mode, msg.robot_mode
        if msg.robot_mode == "reflex" and self._paused_reason is None:
            self._paused_reason = msg.last_error or "robot error"
            self.get_logger().warn(f"robot stopped ({self._paused_reason}): simulation paused")
        elif mode == "reflex" and msg.robot_mode != "reflex" and self._paused_reason is not None:
            self.get_logger().info("robot recovered: re-synchronising the start pose")
            self._paused_reason = None
            self.mapping = None  # the next timer tick re-anchors at the current pose
            self._listen_for_start_pose()

    def _on_recalibrate(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self.effort.recalibrate()
        res.success = True
        res.message = (f"recalibrating from the next {self.effort.config.calibration_samples} "
                       "wrench samples; do not touch the robot")
        self.get_logger().info(res.message)
        return res

    # ------------------------------------------------------------------------------ loop
    def _subscribers_settled(self) -> bool:
        """Before the first start: `wait_for_subscribers` matched the reference publisher
        SUBSCRIBERS_SETTLE_S ago (the publisher sees a match before the subscriber does)."""
        if self.mapping is not None or self.wait_for_subscribers == 0 or self._sequence > 0:
            return True
        now = time.monotonic_ns()
        if self._ref_pub.get_subscription_count() < self.wait_for_subscribers:
            self._subscribers_matched_ns = None
            return False
        if self._subscribers_matched_ns is None:
            self._subscribers_matched_ns = now
        return now - self._subscribers_matched_ns >= SUBSCRIBERS_SETTLE_S * 1e9

    def _ready(self) -> bool:
        if self._paused_reason is not None:
            return False
        done, needed = self.effort.calibration_progress
        matched = self._subscribers_settled()
        if self._latest_pose is None or done < needed or not matched:
            waited_s = (time.monotonic_ns() - self._started_ns) * 1e-9
            if waited_s - self._waiting_logged_s > self.start_pose_timeout_s:
                self._waiting_logged_s = waited_s
                what = ("no start pose on /franka/ee_pose" if self._latest_pose is None
                        else f"calibration {done}/{needed} wrench samples" if done < needed
                        else f"{self._ref_pub.get_subscription_count()} of "
                             f"{self.wait_for_subscribers} subscriptions (wait_for_subscribers) "
                             "matched /exucobot/reference")
                self.get_logger().error(f"still waiting after {waited_s:.0f} s: {what}")
            return False
        if self.mapping is None:
            cal = self.effort.calibration
            if cal is not None:
                self.get_logger().info(
                    f"wrench calibrated from {cal.sample_count} samples: offset "
                    f"{np.round(cal.offset, 3).tolist()}, deadband threshold "
                    f"{np.round(cal.threshold, 3).tolist()} (N, N·m)")
            uip = self.model.uip_state()
            self.mapping = MbsBaseMapping.from_start_pose(
                self._latest_pose, uip.position_m, self.model.rotation_base_from_mbs)
            self.pacer.start(self.model.sim_time_s)
            self._last_sample_sim_s = self.model.sim_time_s
            if self._pose_sub is not None:
                self.destroy_subscription(self._pose_sub)
                self._pose_sub = None
            self.get_logger().info(f"start pose {np.round(self._latest_pose, 4).tolist()} m: "
                                   "simulation running")
        return True

    def _on_sample_timer(self) -> None:
        if not self._ready():
            return
        started_ns, started_cpu_ns = time.perf_counter_ns(), time.thread_time_ns()
        sim_before_s = self.model.sim_time_s
        try:
            self._advance_and_publish()
        finally:
            self._compute_s += (time.perf_counter_ns() - started_ns) * 1e-9
            self._cpu_s += (time.thread_time_ns() - started_cpu_ns) * 1e-9
            self._advanced_s += self.model.sim_time_s - sim_before_s

    def _advance_and_publish(self) -> None:
        assert self.mapping is not None
        wrench = self.effort.output(time.time_ns())
        self.model.set_wrench(self.mapping.vector_to_mbs(wrench.force_base_n))
        report = self.pacer.advance(self.model)
        if report.behind:
            self.behind_reports += 1
            self.get_logger().warn(f"simulation behind real time by {report.lag_s * 1e3:.1f} ms",
                                   throttle_duration_sec=1.0)
        uip = self.model.uip_state()
        duration_s = uip.sim_time_s - self._last_sample_sim_s
        if duration_s <= 0.0:
            return
        self._last_sample_sim_s = uip.sim_time_s
        motion = self.mapping.motion_to_base(uip.position_m, uip.velocity_m_s,
                                             uip.acceleration_m_s2)
        self._sequence += 1
        sample = ReferenceSample(self._sequence, uip.sim_time_s, duration_s, time.time_ns(),
                                 motion.position_base_m, motion.velocity_base_m_s,
                                 motion.acceleration_base_m_s2)
        self._ref_pub.publish(conv.reference_to_msg(sample, self.base_frame))
        # states go out on sample ticks: due times advance by the state period, so the average
        # rate is state_rate_hz even when it does not divide sample_rate_hz (60 of 200 Hz:
        # intervals of 15 and 20 ms)
        period_s = 1.0 / self.state_rate_hz
        due = self._next_state_pub_s
        if uip.sim_time_s >= due - 1e-9 or uip.sim_time_s < due - 2.0 * period_s:  # or restarted
            self._next_state_pub_s = max(self._next_state_pub_s + period_s,
                                         uip.sim_time_s + 0.5 * period_s)
            self._state_pub.publish(conv.mbs_state_to_msg(
                self.model.system_state(), self.model.steps_taken, time.time_ns(),
                self.mbs_frame, self.model_signature))

    def close(self) -> None:
        if self._compute_s > 0.0:
            # one line a benchmark can parse; the factor includes message building and publishing
            print(f"mbs_sim: simulated {self._advanced_s:.3f} s in {self._cpu_s:.3f} s of "
                  f"callback CPU time, {self._compute_s:.3f} s wall (real-time factor "
                  f"{self._advanced_s / max(self._cpu_s, 1e-9):.1f}x CPU, "
                  f"{self._advanced_s / self._compute_s:.1f}x wall, with ROS I/O); behind real "
                  f"time {self.behind_reports} times; {self.rejected_wrenches} wrenches rejected",
                  flush=True)
        else:
            print(f"mbs_sim: never simulated (start pose received: "
                  f"{self._latest_pose is not None}, calibration "
                  f"{self.effort.calibration_progress[0]}/{self.effort.calibration_progress[1]});"
                  f" {self.rejected_wrenches} wrenches rejected", flush=True)
        self.model.close()


def main() -> int:
    return run_node(MbsSim)


if __name__ == "__main__":
    raise SystemExit(main())
