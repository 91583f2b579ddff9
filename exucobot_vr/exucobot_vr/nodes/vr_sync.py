"""vr_sync: the VR PC's node. Mirrors the simulation (MbsState) into a local, non-integrating
Exudyn build of the same model, places it in the VR frame through the tracking chain (robot
end effector from /franka/ee_pose or FK of /franka/joint_states), draws the room, the hand and
the knob, and renders at vr_fps. Shows "stale" when states stop, refuses states that do not fit
the local model. Which state each frame shows, when the view is stale and when a log line repeats
are decided by the ROS-free FrameClock and LogThrottle (scene/); this node feeds them messages,
parameters and the wall clock.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from exucobot_bridge.errors import ExucobotBridgeError
from exucobot_bridge.model import SystemStateArrays
from exucobot_bridge.model.signature import model_signature
from exucobot_bridge.nodes.mbs_sim import parse_model_params
from exucobot_bridge.nodes.node_main import run_node
from exucobot_bridge.nodes.params import declare_config, declare_str_list
from exucobot_interfaces.msg import MbsState
from exucobot_vr.devices import DeviceConfig, DeviceSelection, open_source
from exucobot_vr.devices.web_source import WebDeviceSource
from exucobot_vr.errors import (
    DeviceUnavailableError,
    RendererUnavailableError,
    StartupError,
    StateMismatchError,
    VrConfigError,
)
from exucobot_vr.nodes import conversions as conv
from exucobot_vr.nodes.state_qos import requested_state_qos
from exucobot_vr.scene.frame_clock import Arrival, FrameClock, FrameClockConfig
from exucobot_vr.scene.log_throttle import LogThrottle, deadline_miss_is_logged
from exucobot_vr.scene.mirror_scene import MirrorScene
from exucobot_vr.scene.room_config import RoomConfig
from exucobot_vr.scene.scene_renderer import SceneRenderer
from exucobot_vr.scene.view_config import ViewConfig
from exucobot_vr.tracking import RigidTransform, TrackingChain, TrackingConfig
from exucobot_vr.web.certificate import CertificateError, ensure_certificate, server_context
from exucobot_vr.web.registration import RegistrationError
from exucobot_vr.web.scene_export import SceneExportError
from exucobot_vr.web.viewer_server import WebViewerError
from exucobot_vr.web.web_viewer import WebViewer
from exucobot_vr.web.web_viewer_config import WebViewerConfig

EE_SOURCES = ("pose", "joint_states", "none")
MISMATCH_LOG_PERIOD_NS = 5_000_000_000
"""A refused state is logged at most once per this period (with the count of refused ones)."""


class VrSync(Node):
    def __init__(self) -> None:
        super().__init__("vr_sync")
        self.model = str(self.declare_parameter("model", "pendulum").value)
        self.model_params = parse_model_params(declare_str_list(self, "model_params", []))
        self.model_signature = model_signature(self.model, self.model_params)
        self.sim_node = str(self.declare_parameter("sim_node", "/mbs_sim").value)
        state_topic = str(self.declare_parameter("state_topic", "/exucobot/mbs_state").value)
        state_rate_hz = float(self.declare_parameter("state_rate_hz", 60.0).value)
        deadline_periods = float(self.declare_parameter("deadline_periods", 3.0).value)
        lease_s = float(self.declare_parameter("liveliness_lease_s", 1.0).value)
        stale_after_s = float(self.declare_parameter("stale_after_s", 0.0).value) or lease_s
        self.ee_source = str(self.declare_parameter("ee_source", "pose").value)
        pose_topic = str(self.declare_parameter("pose_topic", "/franka/ee_pose").value)
        joints_topic = str(self.declare_parameter("joint_states_topic",
                                                  "/franka/joint_states").value)
        ee_offset_m = float(self.declare_parameter("ee_offset_m", 0.060).value)
        self.render = bool(self.declare_parameter("render", True).value)
        apply_on_arrival = bool(self.declare_parameter("apply_on_arrival", True).value)
        snapshot = str(self.declare_parameter("snapshot", "").value)
        self._snapshot_path = Path(snapshot) if snapshot else None
        frame_log = str(self.declare_parameter("frame_log", "").value)
        self._frame_log_path = Path(frame_log) if frame_log else None
        if self.ee_source not in EE_SOURCES:
            raise VrConfigError(f"unknown ee_source '{self.ee_source}'; choose one of: "
                                f"{', '.join(EE_SOURCES)}")
        self.tracking = declare_config(self, "tracking", TrackingConfig)
        self.room = declare_config(self, "room", RoomConfig)
        window = self.declare_parameter("view.window_size_px",
                                        list(ViewConfig().window_size_px)).value  # integers
        self.view = declare_config(self, "view", ViewConfig,
                                   overrides={"window_size_px": tuple(window)})
        self.devices = declare_config(self, "devices", DeviceConfig, overrides={
            "static_serials": tuple(declare_str_list(self, "devices.static_serials", [])),
            "static_poses": tuple(self._double_list("devices.static_poses")),
        })
        self.web = declare_config(self, "web", WebViewerConfig)
        qos = requested_state_qos(state_rate_hz, deadline_periods, lease_s)
        self.clock: FrameClock[SystemStateArrays] = FrameClock(FrameClockConfig.at_fps(
            self.tracking.vr_fps, stale_after_s, apply_on_arrival))

        try:
            self.scene = MirrorScene(self.model, self.model_params, self.room)
        except (ValueError, ExucobotBridgeError) as exc:  # ModelLoadError / ModelBuildError
            raise StartupError(f"parameter model={self.model!r}: {exc}") from exc
        self.chain = TrackingChain(self.tracking, self.scene.rotation_base_mbs)
        self.selection = DeviceSelection(self.devices.hhc_serial, self.devices.hand_tracker_serial)
        if self.devices.source == "web" and not self.web.enable:
            raise StartupError("devices.source:=web takes the devices of the headset view: it "
                               "needs web.enable:=true")
        try:
            self.source = open_source(self.devices, self.get_logger().warning)
        except DeviceUnavailableError as exc:
            raise StartupError(f"devices.source={self.devices.source!r}: {exc}") from exc
        self.renderer: SceneRenderer | None = None
        if self.render:
            self.renderer = SceneRenderer(self.scene.system_container, self.view,
                                          self.tracking.vr_fps)
            try:
                self.renderer.start()
            except RendererUnavailableError as exc:
                raise StartupError(str(exc)) from exc
        self.web_viewer: WebViewer | None = None
        self._device_publishers: dict[str, Any] = {}
        if self.web.enable:
            self.web_viewer = self._start_web_viewer()
        self.kinematics: Any = None
        if self.ee_source == "joint_states":
            from exucobot_bridge.kinematics.panda_kinematics import PandaKinematics
            self.kinematics = PandaKinematics(ee_offset_m=ee_offset_m)

        self._ee_position_base_m: np.ndarray | None = None
        self._T_mbs_vr: RigidTransform | None = None
        self._T_vr_mbs: RigidTransform | None = None
        self._counts = {"deadline_missed": 0, "liveliness_lost": 0, "mismatched": 0,
                        "incompatible_qos": 0, "received": 0}
        self._mismatch_log = LogThrottle(MISMATCH_LOG_PERIOD_NS)
        self._other_stream_log = LogThrottle(MISMATCH_LOG_PERIOD_NS)
        self._param_client: AsyncParameterClient | None = None
        self._remote_model_asked = False
        self.remote_model: str | None = None

        events = SubscriptionEventCallbacks(deadline=self._on_deadline,
                                            liveliness=self._on_liveliness,
                                            incompatible_qos=self._on_incompatible_qos)
        self.create_subscription(MbsState, state_topic, self._on_state, qos,
                                 event_callbacks=events)
        robot_qos = QoSProfile(depth=10)
        if self.ee_source == "pose":
            self.create_subscription(PoseStamped, pose_topic, self._on_pose, robot_qos)
        elif self.ee_source == "joint_states":
            self.create_subscription(JointState, joints_topic, self._on_joints, robot_qos)
        self.create_timer(1.0 / self.tracking.vr_fps, self._on_frame)
        self.create_timer(10.0, self._log_summary)
        self.get_logger().info(
            f"mirroring {self.scene.describe()} from {state_topic} (best effort, keep last 1, "
            f"deadline {deadline_periods / state_rate_hz * 1e3:.1f} ms, liveliness lease "
            f"{lease_s:.2f} s, stale after {stale_after_s:.2f} s); robot base in VR at "
            f"{np.round(self.chain.T_vr_robotbase.translation_m, 4).tolist()} m; EE from "
            f"{self.ee_source}; devices: {self.source.description}; "
            f"render {'on' if self.render else 'off'} at {self.tracking.vr_fps:g} Hz")

    def _double_list(self, name: str) -> list[float]:
        value = self.declare_parameter(name, Parameter.Type.DOUBLE_ARRAY).value
        return [] if value is None else [float(v) for v in value]

    # ------------------------------------------------------------------ callbacks
    def _on_state(self, msg: MbsState) -> None:
        self._counts["received"] += 1
        receive_ns = time.time_ns()
        state = conv.state_from_msg(msg)
        if not self._fits(msg, state):
            return
        restarts, others = self.clock.gate_counters.restarts, self.clock.gate_counters.other_stream
        shown = self.clock.receive(Arrival(int(msg.step), conv.stamp_ns(msg.header.stamp),
                                           receive_ns, float(msg.sim_time), state,
                                           int(msg.stream)))
        gate = self.clock.gate_counters
        if gate.restarts > restarts:
            self.get_logger().info(f"new MbsState stream {int(msg.stream):016x} from step "
                                   f"{int(msg.step)}: the simulation restarted; mirroring it")
        elif gate.other_stream > others and self._other_stream_log.allow(time.monotonic_ns()):
            self.get_logger().error(
                f"a second simulation publishes MbsState (stream {int(msg.stream):016x}) while "
                f"the followed one is live: its states are refused ({gate.other_stream} so far)")
        if shown is not None:
            # shown now: applying signals Exudyn's render thread to redraw; the frame tick
            # keeps hand, knob and the stale view going at vr_fps
            self.scene.apply(shown)

    def _on_deadline(self, status: Any) -> None:
        self._counts["deadline_missed"] = int(status.total_count)
        if deadline_miss_is_logged(int(status.total_count), int(status.total_count_change)):
            self.get_logger().warning(
                f"MbsState deadline missed ({status.total_count} in total)")

    def _on_liveliness(self, status: Any) -> None:
        if status.not_alive_count_change > 0:
            self._counts["liveliness_lost"] += int(status.not_alive_count_change)
            self.clock.liveliness_lost()
            self.get_logger().error(
                f"the simulation's MbsState writer lost liveliness (lease expired; "
                f"{self._counts['liveliness_lost']} time(s)): showing stale")
        if status.alive_count_change > 0:  # one report can carry both: a writer lost, one new
            self.get_logger().info("MbsState writer alive")

    def _on_incompatible_qos(self, status: Any) -> None:
        self._counts["incompatible_qos"] = int(status.total_count)
        self.get_logger().error(
            f"MbsState publisher offers an incompatible QoS (policy id {status.last_policy_kind});"
            " the requested deadline/lease must be >= what mbs_sim offers")

    def _on_pose(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        self._ee_position_base_m = np.array([p.x, p.y, p.z])

    def _on_joints(self, msg: JointState) -> None:
        q = conv.joint_positions_from_msg(msg)
        if q is not None:
            self.kinematics.update(q)
            self._ee_position_base_m = self.kinematics.ee_pose()[0]

    # ------------------------------------------------------------------ frame
    def _on_frame(self) -> None:
        now_ns = time.time_ns()
        frame = self.clock.frame(now_ns)
        if frame.apply is not None:
            self.scene.apply(frame.apply)
        self._place_scene(now_ns)
        change = frame.stale_change
        if change is not None:
            if change.warn:
                self.get_logger().warning(f"stale: {change.text}; showing the last valid state")
            elif not change.stale:
                self.get_logger().info("MbsState stream live")
            if self.renderer is not None:
                self.renderer.set_stale(change.stale, change.text)
        if self.renderer is not None:
            self.renderer.frame()
        if self.web_viewer is not None:
            self.web_viewer.frame(frame, self._T_vr_mbs, self.chain.T_vr_robotbase)
            devices = self.web_viewer.handle_requests(self._ee_position_base_m,
                                                      self.chain.T_vr_robotbase, now_ns)
            for name, T_vr_device in devices.items():
                self._device_publisher(name).publish(conv.pose_to_msg(T_vr_device, now_ns, "vr"))
            if isinstance(self.source, WebDeviceSource):
                self.source.update(devices, now_ns)

    def _device_publisher(self, name: str) -> Any:
        """The registered device's topic (PoseStamped, VR frame), created when first seen."""
        publisher = self._device_publishers.get(name)
        if publisher is None:
            topic = f"{self.web.device_topic_prefix}{name}"
            publisher = self.create_publisher(PoseStamped, topic, QoSProfile(depth=10))
            self._device_publishers[name] = publisher
            self.get_logger().info(f"web viewer: publishing the registered {name} on {topic}")
        return publisher

    def _start_web_viewer(self) -> WebViewer:
        logger = self.get_logger()
        try:
            tls = None
            if self.web.https:
                cert, key = ensure_certificate(self.web.certificate_path, self.web.host)
                tls = server_context(cert, key)
                logger.info(f"web viewer: HTTPS with the certificate {cert} (accept it once in "
                            "the headset's browser)")
            viewer = WebViewer(self.web, self.scene, self.view, info=logger.info,
                               warning=logger.warning, tls=tls)
            viewer.start()
        except (WebViewerError, SceneExportError, RegistrationError, CertificateError) as exc:
            raise StartupError(str(exc)) from exc
        stored = viewer.registration
        logger.info(f"web viewer: serving {viewer.url} ({viewer.description}; clients from "
                    f"{self.web.client_range.describe()}); registration: "
                    + ("none yet" if stored is None else
                       f"robot base at {np.round(stored.T_xr_robotbase.translation_m, 4).tolist()}"
                       f" m in the headset's space, from {self.web.registration_path}"))
        return viewer

    def _fits(self, msg: MbsState, state: SystemStateArrays) -> bool:
        """True if a received state fits the local model; a refusal is counted and logged."""
        now_ns = time.monotonic_ns()  # the throttle's clock: immune to wall-clock steps
        try:
            self.scene.check(state)
        except StateMismatchError as exc:
            self._counts["mismatched"] += 1
            self._report_mismatch(exc, now_ns)
            return False
        if msg.model and msg.model != self.model_signature:
            self._counts["mismatched"] += 1
            if self._mismatch_log.allow(now_ns):
                self.get_logger().error(
                    f"model mismatch: the simulation's states come from '{msg.model}', vr_sync "
                    f"loaded '{self.model_signature}'; state refused "
                    f"({self._counts['mismatched']} refused)")
            return False
        return True

    def _report_mismatch(self, exc: StateMismatchError, now_ns: int) -> None:
        if not self._mismatch_log.allow(now_ns):
            return
        remote = (f"mbs_sim ({self.sim_node}) loaded model '{self.remote_model}'"
                  if self.remote_model else f"asking {self.sim_node} which model it loaded")
        self.get_logger().error(f"{exc}; {remote} ({self._counts['mismatched']} refused)")
        if not self._remote_model_asked:
            self._ask_remote_model()

    def _ask_remote_model(self) -> None:
        self._remote_model_asked = True
        self._param_client = AsyncParameterClient(self, self.sim_node)
        if not self._param_client.wait_for_services(timeout_sec=1.0):
            self.get_logger().error(f"{self.sim_node} offers no parameter services; cannot say "
                                    "which model the simulation loaded")
            return
        # one name per request: a declared but unset model_params empties a joint answer
        answers: dict[str, Any] = {}

        def done(name: str) -> Any:
            def record(fut: Any) -> None:
                result = fut.result()
                answers[name] = result.values[0] if result is not None and result.values \
                    else None
                if len(answers) < 2:
                    return
                model = answers["model"]
                if model is None or model.type != ParameterType.PARAMETER_STRING:
                    self.get_logger().error(f"{self.sim_node} did not say which model it loaded")
                    return
                self.remote_model = model.string_value
                params = answers["model_params"]
                params_text = list(params.string_array_value) if params is not None else []
                self.get_logger().error(
                    f"model mismatch: mbs_sim ({self.sim_node}) loaded model "
                    f"'{self.remote_model}' with model_params {params_text}; vr_sync loaded "
                    f"{self.scene.describe()}")
            return record

        for name in ("model", "model_params"):
            self._param_client.get_parameters([name]).add_done_callback(done(name))

    def _place_scene(self, now_ns: int) -> None:
        poses = self.source.poll(now_ns)
        hhc, tracker = self.selection.pick(poses)
        if hhc is not None and self._T_mbs_vr is None:
            self.chain.use_hhc_position(hhc.T_vr_device.translation_m)
        ee = self._ee_position_base_m
        if self._T_mbs_vr is None:
            if ee is None or self.scene.applied_states == 0:
                return
            T_vr_mbs = self.chain.mbs_placement(ee, self.scene.uip_position_mbs_m())
            self._T_mbs_vr = T_vr_mbs.inverse()
            self._T_vr_mbs = T_vr_mbs
            self.scene.place_room(self._T_mbs_vr @ self.chain.T_vr_room)
            self.get_logger().info(
                f"placed the model: MBS origin at "
                f"{np.round(T_vr_mbs.translation_m, 4).tolist()} m in the VR frame (EE "
                f"{np.round(ee, 4).tolist()} m in the robot base frame)")
        T_mbs_vr = self._T_mbs_vr
        if ee is not None:
            self.scene.place_knob(T_mbs_vr.apply(self.chain.ee_position_vr_m(ee)))
        self.scene.place_hand(None if tracker is None
                              else T_mbs_vr @ self.chain.hand_pose_vr(tracker.T_vr_device))

    def counters(self) -> dict[str, object]:
        gate, frames = self.clock.gate_counters, self.clock.counters
        return {**self._counts, "accepted": gate.accepted, "out_of_order": gate.out_of_order,
                "restarts": gate.restarts, "stale_episodes": gate.stale_episodes,
                "other_stream": gate.other_stream,
                "applied": self.scene.applied_states, "frames": frames.frames,
                "missed_frames": frames.missed_frames, "skipped_states": frames.skipped_states,
                "remote_model": self.remote_model,
                **({"web": self.web_viewer.counters()} if self.web_viewer is not None else {})}

    def _log_summary(self) -> None:
        self.get_logger().info(f"vr_sync: {self.counters()}")

    def close(self) -> None:
        if self.web_viewer is not None:
            self.web_viewer.close()
        if self._frame_log_path is not None:
            extra: dict[str, object] = {}
            if self.web_viewer is not None:
                extra = {"web_shown": self.web_viewer.shown_ns(),
                         "web_clients": [vars(s) for s in self.web_viewer.server.client_stats()],
                         "web_closed_ns": time.time_ns()}
            self.clock.log.write(self._frame_log_path, {**self.counters(), **extra})
        if self.renderer is not None:
            if self._snapshot_path is not None:
                try:
                    written = self.renderer.save_image(self._snapshot_path)
                    print(f"[vr_sync] snapshot of the last frame: {written}", flush=True)
                except Exception as exc:  # a failed snapshot must not hide the shutdown
                    print(f"[vr_sync] no snapshot: {exc}", flush=True)
            self.renderer.stop()
        self.source.close()


def main() -> int:
    # loopback only unless the two-PC setup names the link (run_node, README)
    return run_node(VrSync)


if __name__ == "__main__":
    raise SystemExit(main())
