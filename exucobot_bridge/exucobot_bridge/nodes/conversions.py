"""The one module that converts between exucobot messages and core values."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TwistStamped, Vector3, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.loop_process import LoopSnapshot
from exucobot_bridge.loop.status_report import LoopPeriodWindow
from exucobot_bridge.model.model_state import SystemStateArrays
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_interfaces.msg import MbsState, StreamerStatus
from exucobot_interfaces.msg import ReferenceSample as ReferenceSampleMsg

PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))


def time_msg(stamp_ns: int) -> Time:
    return Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)


def stamp_ns(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _v3(values) -> Vector3:
    return Vector3(x=float(values[0]), y=float(values[1]), z=float(values[2]))


def _xyz(v: Vector3) -> tuple[float, float, float]:
    return (v.x, v.y, v.z)


def reference_to_msg(sample: ReferenceSample, frame_id: str,
                     stream: int = 0) -> ReferenceSampleMsg:
    msg = ReferenceSampleMsg()
    msg.header.stamp = time_msg(sample.stamp_ns)
    msg.header.frame_id = frame_id
    msg.sequence = sample.sequence
    msg.stream = stream
    msg.sim_time = sample.sim_time_s
    msg.duration = sample.duration_s
    msg.position = _v3(sample.position_base_m)
    msg.velocity = _v3(sample.velocity_base_m_s)
    msg.acceleration = _v3(sample.acceleration_base_m_s2)
    msg.jerk = _v3(sample.jerk_base_m_s3)
    return msg


def reference_from_msg(msg: ReferenceSampleMsg) -> ReferenceSample:
    return ReferenceSample(
        sequence=int(msg.sequence), sim_time_s=float(msg.sim_time), duration_s=float(msg.duration),
        stamp_ns=stamp_ns(msg.header.stamp), position_base_m=_xyz(msg.position),
        velocity_base_m_s=_xyz(msg.velocity), acceleration_base_m_s2=_xyz(msg.acceleration),
        jerk_base_m_s3=_xyz(msg.jerk))


def mbs_state_to_msg(state: SystemStateArrays, step: int, stamp: int, frame_id: str,
                     model: str = "", stream: int = 0) -> MbsState:
    msg = MbsState()
    msg.model = model
    msg.stream = stream
    msg.header.stamp = time_msg(stamp)
    msg.header.frame_id = frame_id
    msg.sim_time = float(state.sim_time_s)
    msg.step = int(step)
    msg.ode2 = np.asarray(state.ode2, dtype=np.float64).tolist()
    msg.ode2_t = np.asarray(state.ode2_t, dtype=np.float64).tolist()
    msg.ode1 = np.asarray(state.ode1, dtype=np.float64).tolist()
    msg.algebraic = np.asarray(state.algebraic, dtype=np.float64).tolist()
    msg.data = np.asarray(state.data, dtype=np.float64).tolist()
    return msg


def mbs_state_from_msg(msg: MbsState) -> SystemStateArrays:
    return SystemStateArrays.from_arrays(ode2=msg.ode2, ode2_t=msg.ode2_t, ode1=msg.ode1,
                                         algebraic=msg.algebraic, data=msg.data,
                                         sim_time_s=msg.sim_time)


def wrench_from_msg(msg: WrenchStamped) -> np.ndarray:
    f, t = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def pose_msg(tick: np.void, frame_id: str) -> PoseStamped:
    """`tick`: a loop tick by name (`loop_layout.tick_fields`, or a state record's fields)."""
    msg = PoseStamped()
    _stamp(msg.header, tick, frame_id)
    p, q = tick["position_base_m"], tick["orientation_base_xyzw"]
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = map(float, p)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = map(float, q)
    return msg


def joint_state_msg(tick: np.void) -> JointState:
    msg = JointState()
    _stamp(msg.header, tick)
    msg.name = list(PANDA_JOINTS)
    msg.position = tick["q_rad"].tolist()
    msg.velocity = tick["dq_rad_s"].tolist()
    return msg


def _stamp(header: Header, tick: np.void, frame_id: str = "") -> None:
    """Stamp with the control loop's wall clock at that tick."""
    header.stamp = time_msg(int(tick["wall_time_ns"]))
    header.frame_id = frame_id


def wrench_msg(tick: np.void, frame_id: str) -> WrenchStamped:
    msg = WrenchStamped()
    _stamp(msg.header, tick, frame_id)
    w = tick["wrench_base"]
    msg.wrench.force, msg.wrench.torque = _v3(w[:3]), _v3(w[3:])
    return msg


def twist_msg(tick: np.void, frame_id: str) -> TwistStamped:
    msg = TwistStamped()
    _stamp(msg.header, tick, frame_id)
    t = tick["twist_base"]
    msg.twist.linear, msg.twist.angular = _v3(t[:3]), _v3(t[3:])
    return msg


def status_msg(snap: LoopSnapshot, text: dict[str, str], frame_id: str,
               periods: LoopPeriodWindow | None = None, ring_full: int = 0,
               arrival_gap_max_s: float = 0.0) -> StreamerStatus:
    """The bridge's StreamerStatus from the loop's state record of one tick, its text slot and
    the node's intake figures of the status window (periods: the window's loop periods, None
    when unknown; ring_full: samples the ring refused; arrival_gap_max_s: the largest gap
    between arriving samples)."""
    f = snap.fields
    msg = StreamerStatus()
    msg.header.stamp = time_msg(int(f["wall_time_ns"]))
    msg.header.frame_id = frame_id
    msg.state = L.STATE_NAMES[int(f["streamer_state"])]
    msg.buffer_fill, msg.buffer_target = int(f["fill"]), int(f["target_fill"])
    msg.underruns, msg.late_samples = int(f["underruns"]), int(f["late"])
    msg.duplicate_samples = int(f["duplicates"])
    msg.dropped_samples = int(f["dropped"]) + ring_full
    msg.skipped_samples = int(f["skipped"])
    msg.reference_arrival_gap_max = arrival_gap_max_s
    msg.rejected_samples = int(f["rejected"])
    msg.last_reject_reason = text.get("last_reject_reason", "")
    msg.drift, msg.skew_factor = float(f["drift_m"]), float(f["skew_factor"])
    msg.limit_clamps = int(f["clamps"])
    msg.tracking_episodes = int(f["episodes"])
    msg.farthest_off_reference = float(f["farthest_m"])
    if periods is not None:
        msg.loop_period_mean, msg.loop_period_p99 = periods.mean_s, periods.p99_s
        msg.loop_period_max, msg.loop_overruns = periods.max_s, periods.overruns
        msg.loop_period_histogram_bin_s = periods.histogram_bin_s
        msg.loop_period_histogram = list(periods.histogram)
    msg.robot_mode = L.ROBOT_MODES[int(f["mode"])]
    msg.command_success_rate = float(f["success_rate"])
    msg.last_error = text.get("last_error", "")
    return msg
