"""The session's topics: each one's name, message type and the QoS its publisher offers.

One place for the nodes that publish them (mbs_sim, franka_bridge, effort_replay), the
recorder, which subscribes to them from its start instead of waiting for a publisher to show
up in the graph (so a publisher that does not wait for its readers is recorded from its match
on), and the harness's recording of a simulated-time run.
"""

from __future__ import annotations

from dataclasses import dataclass

from rclpy.duration import Duration
from rclpy.qos import LivelinessPolicy, QoSProfile, ReliabilityPolicy

REFERENCE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
"""mbs_sim's reference samples: best effort, a late sample is worth less than the next one."""
STATE_QOS = QoSProfile(depth=10)
"""Reliable, keep last 10: the bridge's pose, joint states, commanded twist and status."""
WRENCH_QOS = QoSProfile(depth=250)
"""Reliable, ~1 s of the bridge's 250 Hz wrench, published and subscribed alike: a reliable
keep-last writer overwrites what a lagging reader has not acknowledged, so its history bounds
the loss as much as the reader's (with 10, a node starved to a 1.2-core quota lost the untouched
start of a replayed push and calibrated its deadband on the push itself)."""
USER_WRENCH_OUTPUT_QOS = QoSProfile(depth=2500)
"""effort_replay's user wrenches: reliable, 10 s at 250 Hz, every wrench of a push counts: a
reliable keep-last writer overwrites what a reader has not acknowledged, and with 256 (~1 s)
a starved observer missed 62 of a push's 695 wrenches (two sessions side by side on 2 cores).
A replay is a file's worth of small messages; 10 s of them is about 0.3 MB of history."""
MBS_STATE_LEASE_S = 0.5
DEFAULT_STATE_RATE_HZ = 60.0
"""mbs_sim's default `state_rate_hz` (SimSessionConfig), for the offered QoS of the table."""


def mbs_state_qos(state_rate_hz: float) -> QoSProfile:
    """MbsState offered QoS (exucobot_vr/nodes/state_qos.py requests a compatible one): best
    effort, keep last 1; deadline 2 state periods, liveliness AUTOMATIC with a 0.5 s lease (the
    VR side requests >= both). No lifespan: keep last 1 already hands the reader only the newest
    state, and a lifespan would drop that newest one exactly when the mirror is starved (or the
    two PCs' clocks disagree), leaving the view empty for good; how old the shown state is,
    the mirror's stale rule and frame log say."""
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                      deadline=Duration(nanoseconds=int(2e9 / state_rate_hz)),
                      liveliness=LivelinessPolicy.AUTOMATIC,
                      liveliness_lease_duration=Duration(nanoseconds=int(MBS_STATE_LEASE_S * 1e9)))


@dataclass(frozen=True)
class SessionTopic:
    """A topic of the session: `topic` name, `type_name` ('pkg/msg/Name'), and `offered_qos`,
    the QoS its publisher offers."""

    topic: str
    type_name: str
    offered_qos: QoSProfile


SESSION_TOPICS: tuple[SessionTopic, ...] = (
    SessionTopic("/exucobot/reference", "exucobot_interfaces/msg/ReferenceSample",
                 REFERENCE_QOS),
    SessionTopic("/exucobot/mbs_state", "exucobot_interfaces/msg/MbsState",
                 mbs_state_qos(DEFAULT_STATE_RATE_HZ)),
    SessionTopic("/franka/ee_pose", "geometry_msgs/msg/PoseStamped", STATE_QOS),
    SessionTopic("/franka/joint_states", "sensor_msgs/msg/JointState", STATE_QOS),
    SessionTopic("/franka/external_wrench", "geometry_msgs/msg/WrenchStamped", WRENCH_QOS),
    SessionTopic("/franka/commanded_twist", "geometry_msgs/msg/TwistStamped", STATE_QOS),
    SessionTopic("/franka/status", "exucobot_interfaces/msg/StreamerStatus", STATE_QOS),
    SessionTopic("/franka/user_wrench", "geometry_msgs/msg/WrenchStamped",
                 USER_WRENCH_OUTPUT_QOS),
)


def session_topic(topic: str) -> SessionTopic:
    """The session topic named `topic`; KeyError names it when it is not one."""
    for entry in SESSION_TOPICS:
        if entry.topic == topic:
            return entry
    raise KeyError(f"{topic!r} is not a session topic; they are "
                   + ", ".join(t.topic for t in SESSION_TOPICS))
