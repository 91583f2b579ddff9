"""franka_bridge: ReferenceSample in, 1 kHz Cartesian velocity to the robot, robot state out.

The 1 kHz loop runs in its own process (loop/loop_process.py); this node only moves messages
to and from its shared memory. What it decides on the way lives in loop/: which reference samples
go in (reference_intake.py), which user wrenches and with which send time (user_wrench_intake.py),
the status window's loop-period statistics (status_report.py). Topics, parameters and QoS:
exucobot_bridge/README.md.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from exucobot_bridge.effort.inertia_compensation import InertiaCompensationConfig
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.loop_config import BACKEND_LIMITS, LoopConfig, ScriptedPush
from exucobot_bridge.loop.loop_process import LoopProcess, LoopSnapshot
from exucobot_bridge.loop.reference_intake import ReferenceIntake
from exucobot_bridge.loop.rejection_report import RejectionReport
from exucobot_bridge.loop.status_report import LoopPeriodWindows
from exucobot_bridge.loop.tick_history import TickBacklog
from exucobot_bridge.loop.tracking_episode_report import EpisodeTotals, TrackingEpisodeReport
from exucobot_bridge.loop.user_wrench_intake import UserWrenchIntake
from exucobot_bridge.loop.user_wrench_playout import CAPACITY as USER_WRENCH_RING_CAPACITY
from exucobot_bridge.nodes import conversions as conv
from exucobot_bridge.nodes.node_main import run_node
from exucobot_bridge.nodes.params import declare_config
from exucobot_bridge.nodes.session_topics import REFERENCE_QOS, STATE_QOS, WRENCH_QOS
from exucobot_bridge.robot.franka_config import FrankaConfig
from exucobot_bridge.robot.mock_panda import MockPandaConfig
from exucobot_bridge.trajectory.limit_profiles import PANDA, LimitProfile, profile_for
from exucobot_bridge.trajectory.streamer_config import StreamerConfig
from exucobot_interfaces.msg import ReferenceSample as ReferenceSampleMsg
from exucobot_interfaces.msg import StreamerStatus

USER_WRENCH_QOS = QoSProfile(depth=USER_WRENCH_RING_CAPACITY)
"""Reliable, as deep as the ring into the loop (~1 s at 250 Hz): every wrench of a push counts,
also when this node falls behind for a while (a history of 10 lost wrenches of a replayed push
on a starved machine)."""


FILLED_WHAT = {"/franka/ee_pose": "poses", "/franka/joint_states": "joint states",
               "/franka/external_wrench": "wrenches", "/franka/commanded_twist": "twists"}


class FrankaBridge(Node):
    def __init__(self, force_backend: str | None = None) -> None:
        super().__init__("franka_bridge")
        backend = self.declare_parameter("backend", force_backend or "mock").value
        if force_backend is not None and backend != force_backend:
            raise ConfigError(f"parameter backend={backend!r}: this executable runs only "
                              f"backend {force_backend!r}")
        robot = self.declare_parameter("robot", "").value  # "" = the backend's robot
        self.frame_id = self.declare_parameter("base_frame", "panda_link0").value
        rates = {name: float(self.declare_parameter(name, default).value) for name, default in (
            ("pose_rate_hz", 100.0), ("joint_state_rate_hz", 50.0), ("wrench_rate_hz", 250.0),
            ("twist_rate_hz", 50.0), ("status_rate_hz", 10.0))}
        for name, value in rates.items():
            if not 0.0 < value <= 1000.0:
                raise ConfigError(f"parameter {name}={value} must be in (0, 1000] Hz")
        profile = self._limit_profile(str(backend), str(robot))
        streamer = declare_config(self, "streamer", StreamerConfig)
        mock = declare_config(self, "mock", MockPandaConfig, overrides={"limits": profile},
                              skip=("q_start_rad", "q_home_rad", "start_time_ns"))
        push_force = self.declare_parameter("mock.push_force_n", [0.0, 0.0, 0.0]).value
        push_start = float(self.declare_parameter("mock.push_start_s", 0.0).value)
        push_duration = float(self.declare_parameter("mock.push_duration_s", 0.0).value)
        push = (ScriptedPush(tuple(float(f) for f in push_force), push_start, push_duration)
                if push_duration > 0.0 else None)
        inertia = declare_config(self, "inertia_compensation", InertiaCompensationConfig)
        cutoff = float(self.declare_parameter(
            "inertia_compensation.acceleration_cutoff_hz", 0.0).value)
        if cutoff > 0.0:
            inertia = replace(inertia, acceleration_cutoff_hz=cutoff)
        franka = declare_config(self, "franka", FrankaConfig)
        self.config = declare_config(self, "", LoopConfig, overrides=dict(
            backend=backend, streamer=streamer, mock=mock, franka=franka, scripted_push=push,
            inertia_compensation=inertia))
        if backend != "mock":
            franka.require_ip(str(backend))
        self._rates = rates
        self._robot_name = profile.name
        self._started = False

    def start(self) -> None:
        """Start the control loop (connect to the robot) and the node's I/O; run_node calls it
        once the executor and parameter checks passed, so a refused start never reaches the
        robot (nodes/node_main.py, StartsAfterChecks)."""
        self.loop = LoopProcess(self.config)
        self._started = True
        try:
            self._connect(self._rates)
        except BaseException:
            self.loop.close()  # the robot ramps to rest; the loop process does not outlive us
            raise
        self.get_logger().info(f"control loop started: backend {self.config.backend}, robot "
                               f"{self._robot_name}")

    def _connect(self, rates: dict[str, float]) -> None:
        """Publishers, subscriptions, the recover service and the output timers."""
        self._last_errors = 0
        self._references = ReferenceIntake(self.frame_id)
        self._user_wrenches = UserWrenchIntake.from_config(self.config)
        self._loop_periods = LoopPeriodWindows(self.loop.period_histogram())
        self._rejections = RejectionReport()
        self._episodes = TrackingEpisodeReport()
        self._pose_pub = self.create_publisher(PoseStamped, "/franka/ee_pose", STATE_QOS)
        self._joint_pub = self.create_publisher(JointState, "/franka/joint_states", STATE_QOS)
        self._wrench_pub = self.create_publisher(WrenchStamped, "/franka/external_wrench",
                                                 WRENCH_QOS)
        # each state topic one tick per period at its rate, late timers and a starved node
        # made up from the loop's tick history (loop/tick_history.py)
        self._ticks = TickBacklog(L.TICK_WORDS, L.S_ROBOT_TIME_NS)
        self._fills = {topic: self._ticks.fill(round(1e9 / rates[rate])) for topic, rate in (
            ("/franka/ee_pose", "pose_rate_hz"), ("/franka/joint_states", "joint_state_rate_hz"),
            ("/franka/external_wrench", "wrench_rate_hz"),
            ("/franka/commanded_twist", "twist_rate_hz"))}
        self._twist_pub = self.create_publisher(TwistStamped, "/franka/commanded_twist",
                                                STATE_QOS)
        self._status_pub = self.create_publisher(StreamerStatus, "/franka/status", STATE_QOS)
        self._reference_sub = self.create_subscription(
            ReferenceSampleMsg, "/exucobot/reference",
            lambda msg: self._drain(self._reference_sub, self._on_reference, msg), REFERENCE_QOS)
        self._user_wrench_sub = self.create_subscription(
            WrenchStamped, "/franka/user_wrench",
            lambda msg: self._drain(self._user_wrench_sub, self._on_user_wrench, msg),
            USER_WRENCH_QOS)
        self.create_service(Trigger, "/franka/recover", self._on_recover)
        self.create_timer(1.0 / rates["pose_rate_hz"], self._publish_pose)
        self.create_timer(1.0 / rates["joint_state_rate_hz"], self._publish_joint_state)
        self.create_timer(1.0 / rates["wrench_rate_hz"], self._publish_wrench)
        self.create_timer(1.0 / rates["twist_rate_hz"], self._publish_twist)
        self.create_timer(1.0 / rates["status_rate_hz"], self._publish_status)

    @staticmethod
    def _limit_profile(backend: str, robot: str) -> LimitProfile:
        """The limits follow the backend (fr3 → FR3, panda → Panda); `robot` picks the mock's
        (default Panda) and, for a real backend, may only confirm it."""
        try:
            profile = profile_for(robot or BACKEND_LIMITS.get(backend, PANDA).name)
        except Exception as exc:
            raise ConfigError(f"parameter robot={robot!r}: {exc}") from exc
        expected = BACKEND_LIMITS.get(backend)
        if expected is not None and profile is not expected:
            raise ConfigError(f"parameter robot={robot!r} contradicts backend {backend!r}, which "
                              f"drives the {expected.name} (its limits); leave robot unset")
        return profile

    # ------------------------------------------------------------------------------ inputs
    @staticmethod
    def _drain(sub: Subscription, handle: Callable[[Any], None], first: Any) -> None:
        """Handle the message the executor took, then every message already queued behind it.

        The executor takes one message per subscription per pass over all its timers and
        subscriptions; at 250 Hz a pass longer than 4 ms (a busy CPU) would otherwise let a
        queue build up and every wrench behind it arrive late. Bounded by the queue's depth.
        """
        handle(first)
        with sub.handle:
            for _ in range(sub.qos_profile.depth):
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is None:
                    return
                handle(taken[0])
    def _on_reference(self, msg: ReferenceSampleMsg) -> None:
        decision = self._references.offer(msg.sequence, msg.header.frame_id, time.monotonic(),
                                          msg.stream)
        if decision.log is not None and decision.level == "info":
            self.get_logger().info(decision.log)
        elif decision.log is not None:
            self.get_logger().warn(decision.log, throttle_duration_sec=1.0)
        if not decision.accept:
            return
        if decision.resync:  # before the new stream's first sample reaches the loop
            self.loop.request_resync()
        if not self.loop.push_sample(conv.reference_from_msg(msg)):
            self._references.refused_by_ring()
            self.get_logger().warn("reference ring full: the control loop is not consuming",
                                   throttle_duration_sec=1.0)

    def _on_user_wrench(self, msg: WrenchStamped) -> None:
        wrench = conv.wrench_from_msg(msg)
        decision = self._user_wrenches.offer(wrench, conv.stamp_ns(msg.header.stamp),
                                             time.time_ns())
        if decision.clock_warning:
            self.get_logger().warn(decision.clock_warning)
        if decision.send_ns is None:
            if decision.ignored:
                self.get_logger().warn(decision.ignored, throttle_duration_sec=1.0)
            return
        if not self.loop.push_user_wrench(wrench, decision.send_ns):
            self.get_logger().warn("user wrench ring full: the control loop is not consuming",
                                   throttle_duration_sec=1.0)

    def _on_recover(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        error = self.loop.text()["last_error"]
        self.loop.request_recover()
        res.success = True
        res.message = f"recovery requested (last error: {error or 'none'})"
        self.get_logger().info(res.message)
        return res

    # ------------------------------------------------------------------------------ outputs
    def _publish_pose(self) -> None:
        if not self.loop.alive:
            self.get_logger().error("control loop process is not running: no commands reach "
                                    "the robot (restart franka_bridge)",
                                    throttle_duration_sec=1.0)
            return
        ticks, snap = self._new_ticks("/franka/ee_pose")
        for tick in ticks:
            self._pose_pub.publish(conv.pose_msg(tick, self.frame_id))
        errors = int(snap.fields["errors"])
        if errors != self._last_errors:
            self._last_errors = errors
            self.get_logger().error(f"robot error: {self.loop.text()['last_error']} — motion "
                                    "stopped; call /franka/recover")

    def _new_ticks(self, topic: str) -> tuple[list[np.void], LoopSnapshot]:
        """The ticks `topic` publishes now, by name (`PeriodFill`: the latest state, after any
        the publisher missed), and the loop's latest state."""
        self._ticks.add(self.loop.drain_tick_history())  # before the snapshot: none newer
        snap = self.loop.snapshot()
        return ([L.tick_fields(words) for words in
                 self._fills[topic].take(snap.record[:L.TICK_WORDS])], snap)

    def _publish_joint_state(self) -> None:
        for tick in self._new_ticks("/franka/joint_states")[0]:
            self._joint_pub.publish(conv.joint_state_msg(tick))

    def _publish_wrench(self) -> None:
        for tick in self._new_ticks("/franka/external_wrench")[0]:
            self._wrench_pub.publish(conv.wrench_msg(tick, self.frame_id))

    def _publish_twist(self) -> None:
        for tick in self._new_ticks("/franka/commanded_twist")[0]:
            self._twist_pub.publish(conv.twist_msg(tick, self.frame_id))

    def _publish_status(self) -> None:
        snap, text = self.loop.snapshot(), self.loop.text()
        rejected = self._rejections.take(int(snap.fields["rejected"]), text["last_reject_reason"],
                                         time.monotonic())
        if rejected is not None:
            self.get_logger().warning(rejected)
        f = snap.fields
        episode = self._episodes.take(
            EpisodeTotals(int(f["episodes"]), float(f["time_off_s"]), float(f["farthest_m"]),
                          float(f["episode_s"]), float(f["episode_max_m"])), time.monotonic())
        if episode is not None:
            self.get_logger().info(episode)
        periods = self._loop_periods.take(self.loop.period_histogram())
        msg = conv.status_msg(snap, text, self.frame_id, periods, self._references.ring_full,
                              self._references.take_arrival_gap_max_s())
        self._status_pub.publish(msg)

    def close(self) -> None:
        """Ramp the robot to rest and end the loop process (also after a crash); nothing to do
        for a node refused before start()."""
        if not self._started:
            return
        try:
            arrivals = self._user_wrenches.arrivals
            if arrivals.received:
                self.get_logger().info(arrivals.summary())
            for topic, fill in self._fills.items():
                if fill.filled:
                    self.get_logger().info(
                        f"{topic}: {fill.filled} {FILLED_WHAT[topic]} published from the loop's "
                        "history for times this node's timer was late or it had no CPU")
        finally:
            self._close_loop()

    def _close_loop(self) -> None:
        if self.loop.close():
            self.get_logger().info("control loop stopped: motion finished (ramped to rest, "
                                   "motion_finished sent)")
        elif self.loop.terminated:
            self.get_logger().error(
                "control loop ended without finishing the motion: its process did not end "
                f"within {self.loop.config.stop_timeout_s + 2.0:.0f} s of the stop request and "
                "was terminated")
        else:
            self.get_logger().error("control loop ended without finishing the motion")


def main() -> int:
    return run_node(FrankaBridge)


def main_mock() -> int:
    return run_node(lambda: FrankaBridge(force_backend="mock"))


if __name__ == "__main__":
    raise SystemExit(main())
