"""mbs_sim: an Exudyn model in real time, pushed by the measured wrench, streaming its UIP.

Waits for the robot's start pose (/franka/ee_pose) and a calibrated effort filter (while the
robot is untouched), then every 1/sample_rate_hz advances the model to real time, publishes the
UIP motion mapped into the robot base frame as ReferenceSample, and MbsState at state_rate_hz.
Pauses while the robot reports an error and re-synchronises its start pose after recovery.
`wait_for_subscribers` N > 0: the first start also waits until N subscriptions matched the
reference topic (the bridge, a recorder, an observer), so they get the stream from sample 1.
"""

from __future__ import annotations

import secrets
import time

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node
from std_srvs.srv import Trigger

from exucobot_bridge.effort import EffortFilter, EffortFilterConfig
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.model import InteractiveModel, ModelConfig
from exucobot_bridge.model.signature import model_signature
from exucobot_bridge.nodes import conversions as conv
from exucobot_bridge.nodes.node_main import run_node
from exucobot_bridge.nodes.params import declare_config, declare_str_list
from exucobot_bridge.nodes.session_topics import (
    REFERENCE_QOS,
    STATE_QOS,
    WRENCH_QOS,
    mbs_state_qos,
)
from exucobot_bridge.simulation.sim_session import LogEvent, Phase, SimSession, SimSessionConfig
from exucobot_interfaces.msg import MbsState, StreamerStatus
from exucobot_interfaces.msg import ReferenceSample as ReferenceSampleMsg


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
    """Translates messages and parameters for :class:`SimSession`, which decides."""

    def __init__(self) -> None:
        super().__init__("mbs_sim")
        model_name = self.declare_parameter("model", "pendulum").value
        model_params = parse_model_params(declare_str_list(self, "model_params", []))
        self.mbs_frame = self.declare_parameter("mbs_frame", "mbs").value
        config = declare_config(self, "", SimSessionConfig)
        self.base_frame = config.base_frame
        locked = tuple(declare_str_list(self, "locked_axes", []))
        model_config = declare_config(self, "model_config", ModelConfig,
                                      overrides={"locked_axes": locked})
        effort_config = declare_config(self, "effort", EffortFilterConfig)
        try:
            model = InteractiveModel.load(model_name, model_params, model_config)
            self.model_signature = model_signature(str(model_name), model_params)
        except Exception as exc:  # ModelLoadError / ModelBuildError name the model
            raise ConfigError(f"parameter model={model_name!r}: {exc}") from exc
        self.session = SimSession(model, EffortFilter(effort_config), config, time.monotonic_ns)
        self.model = model
        self._compute_s = 0.0
        self._cpu_s = 0.0
        self._advanced_s = 0.0
        self._ref_pub = self.create_publisher(ReferenceSampleMsg, "/exucobot/reference",
                                              REFERENCE_QOS)
        # this run's stream id: the bridge and the mirror tell a restarted or a second
        # simulation by it
        self.stream = secrets.randbits(63) | 1
        self._state_pub = self.create_publisher(MbsState, "/exucobot/mbs_state",
                                                mbs_state_qos(config.state_rate_hz))
        self._pose_sub = None
        self._follow_start_pose_need()
        self.create_subscription(WrenchStamped, "/franka/external_wrench", self._on_wrench,
                                 WRENCH_QOS)
        self.create_subscription(StreamerStatus, "/franka/status", self._on_status, STATE_QOS)
        self.create_service(Trigger, "/mbs_sim/recalibrate", self._on_recalibrate)
        self.create_timer(1.0 / config.sample_rate_hz, self._on_sample_timer)
        self.get_logger().info(
            f"model '{model.name}' built ({model.build_info.initial_state}); waiting "
            f"for the start pose on /franka/ee_pose and {effort_config.calibration_samples} "
            "untouched wrench samples for calibration")

    def _log(self, event: LogEvent | None) -> None:
        # one call site per severity: rclpy refuses a severity change at the same call site
        if event is None:
            return
        if event.level == "error":
            self.get_logger().error(event.text)
        elif event.level == "warn":
            self.get_logger().warning(event.text)
        else:
            self.get_logger().info(event.text)

    def _follow_start_pose_need(self) -> None:
        """Subscribe the pose only while the session needs a start pose (it comes at 1 kHz)."""
        if self.session.needs_start_pose and self._pose_sub is None:
            self._pose_sub = self.create_subscription(PoseStamped, "/franka/ee_pose",
                                                      self._on_pose, STATE_QOS)
        elif not self.session.needs_start_pose and self._pose_sub is not None:
            self.destroy_subscription(self._pose_sub)
            self._pose_sub = None

    # ------------------------------------------------------------------------------ inputs
    def _on_pose(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        self._log(self.session.on_pose(msg.header.frame_id, (p.x, p.y, p.z), time.time_ns()))

    def _on_wrench(self, msg: WrenchStamped) -> None:
        self._log(self.session.on_wrench(msg.header.frame_id, conv.wrench_from_msg(msg),
                                         time.time_ns()))

    def _on_status(self, msg: StreamerStatus) -> None:
        self._log(self.session.on_robot_status(msg.robot_mode, msg.last_error))
        self._follow_start_pose_need()

    def _on_recalibrate(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        res.success = True
        res.message = self.session.recalibrate()
        self.get_logger().info(res.message)
        return res

    # ------------------------------------------------------------------------------ loop
    def _on_sample_timer(self) -> None:
        started_ns, started_cpu_ns = time.perf_counter_ns(), time.thread_time_ns()
        sim_before_s = self.model.sim_time_s
        running = self.session.phase is Phase.RUNNING
        subscribers = (self._ref_pub.get_subscription_count()
                       if self.session.needs_subscriber_count else 0)
        tick = self.session.tick(time.time_ns(), subscribers)
        for event in tick.events:
            self._log(event)
        for sample in tick.samples:
            self._ref_pub.publish(conv.reference_to_msg(sample, self.base_frame, self.stream))
        if tick.state_due:
            self._state_pub.publish(conv.mbs_state_to_msg(
                self.model.system_state(), self.model.steps_taken, time.time_ns(),
                self.mbs_frame, self.model_signature, self.stream))
        self._follow_start_pose_need()
        if running or self.session.phase is Phase.RUNNING:
            self._compute_s += (time.perf_counter_ns() - started_ns) * 1e-9
            self._cpu_s += (time.thread_time_ns() - started_cpu_ns) * 1e-9
            self._advanced_s += self.model.sim_time_s - sim_before_s

    def close(self) -> None:
        s = self.session
        if self._compute_s > 0.0:
            # one line a benchmark can parse; the factor includes message building and publishing
            print(f"mbs_sim: simulated {self._advanced_s:.3f} s in {self._cpu_s:.3f} s of "
                  f"callback CPU time, {self._compute_s:.3f} s wall (real-time factor "
                  f"{self._advanced_s / max(self._cpu_s, 1e-9):.1f}x CPU, "
                  f"{self._advanced_s / self._compute_s:.1f}x wall, with ROS I/O); behind real "
                  f"time {s.behind_reports} times; {s.rejected_wrenches} wrenches rejected",
                  flush=True)
        else:
            print(f"mbs_sim: never simulated ({s.waiting_summary()}); "
                  f"{s.rejected_wrenches} wrenches rejected", flush=True)
        self.model.close()


def main() -> int:
    return run_node(MbsSim)


if __name__ == "__main__":
    raise SystemExit(main())
