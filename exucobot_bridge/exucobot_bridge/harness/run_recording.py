"""A simulated-time run as the MCAP the recorder writes, so `exucobot-report` reads it.

The same topics, types, schemas and offered QoS as a recording of the real nodes:
/exucobot/reference (mbs_sim's samples), /franka/ee_pose, /franka/external_wrench and
/franka/status (the bridge node's messages, built by the node's own conversions from the loop's
state record of that tick). Log and publish times are the senders' clocks in the run (robot
time for the bridge, the simulation PC's for mbs_sim).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.serialization import serialize_message

from exucobot_bridge.harness.system_sim import SystemRun
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.loop_process import LoopSnapshot
from exucobot_bridge.nodes import conversions as conv
from exucobot_bridge.nodes.recorder import offered_qos
from exucobot_bridge.nodes.session_topics import session_topic
from exucobot_bridge.recording.qos_yaml import offered_qos_yaml
from exucobot_bridge.recording.session_writer import ChannelSpec, SessionWriter
from exucobot_interfaces.msg import StreamerStatus

FRAME = "panda_link0"
CHANNELS = tuple(session_topic(name) for name in (
    "/exucobot/reference", "/franka/ee_pose", "/franka/external_wrench", "/franka/status"))


def write_mcap(run: SystemRun, path: Path) -> int:
    """Write `run` (made with keep_messages=True) to `path`; returns the messages written."""
    if not run.samples:
        raise ValueError("the run kept no messages: run it with keep_messages=True")
    writer = SessionWriter(Path(path))
    for channel in CHANNELS:
        writer.add_channel(ChannelSpec(channel.topic, channel.type_name,
                                       offered_qos_yaml([offered_qos(channel.offered_qos)])))
    rows: list[tuple[int, str, Any]] = [
        (s.stamp_ns, "/exucobot/reference", conv.reference_to_msg(s, FRAME)) for s in run.samples]
    for topic, record, last_error in run.bridge_published:
        snap = LoopSnapshot(0, record, L.state_fields(record))
        msg: PoseStamped | WrenchStamped | StreamerStatus = (
            conv.pose_msg(snap.fields, FRAME) if topic == "/franka/ee_pose" else
            conv.wrench_msg(snap.fields, FRAME) if topic == "/franka/external_wrench" else
            conv.status_msg(snap, {"last_error": last_error}, FRAME))
        rows.append((int(snap.fields["wall_time_ns"]), topic, msg))
    rows.sort(key=lambda row: row[0])
    for stamp_ns, topic, msg in rows:
        writer.write(topic, stamp_ns, stamp_ns, serialize_message(msg))
    writer.close({"exucobot_harness": {"description": "simulated-time run (harness/system_sim)"}})
    return len(rows)
