"""Expanded ros2msg definitions: rosbag2's layout, every dependency once, readable by mcap_ros2."""

from __future__ import annotations

import pytest
from geometry_msgs.msg import WrenchStamped
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from exucobot_bridge.recording.errors import MessageDefinitionError
from exucobot_bridge.recording.message_definitions import (
    SEPARATOR,
    expanded_definition,
    normalise_type,
    schema_name,
)
from exucobot_interfaces.msg import MbsState, ReferenceSample, StreamerStatus


def sections(text: str) -> list[str]:
    return [line.removeprefix("MSG: ") for line in text.splitlines() if line.startswith("MSG: ")]


def test_wrench_stamped_lists_each_dependency_once_in_order_of_use() -> None:
    text = expanded_definition("geometry_msgs/msg/WrenchStamped")
    assert text.startswith("# A wrench with reference coordinate frame and timestamp")
    # named as rosbag2 names them (as a .msg field spells the type): Foxglove's decoders
    # found no std_msgs/Header under "MSG: std_msgs/msg/Header"
    assert sections(text) == ["std_msgs/Header", "geometry_msgs/Wrench",
                              "builtin_interfaces/Time", "geometry_msgs/Vector3"]
    assert text.count(SEPARATOR) == 4 and len(SEPARATOR) == 80


def test_project_messages_expand_with_their_geometry_dependencies() -> None:
    text = expanded_definition("exucobot_interfaces/msg/ReferenceSample")
    assert "geometry_msgs/Vector3" in sections(text)
    assert "float64 duration" in text


def decode(type_name: str, msg) -> object:
    schema = Schema(id=1, name=type_name, encoding="ros2msg",
                    data=expanded_definition(type_name).encode())
    return DecoderFactory().decoder_for("cdr", schema)(serialize_message(msg))


def test_an_independent_decoder_reads_rclpy_messages_with_these_schemas() -> None:
    w = WrenchStamped()
    w.header.frame_id = "panda_link0"
    w.header.stamp.sec = 12
    w.wrench.force.x, w.wrench.torque.z = 4.5, -0.25
    out = decode("geometry_msgs/msg/WrenchStamped", w)
    assert (out.header.frame_id, out.header.stamp.sec) == ("panda_link0", 12)
    assert (out.wrench.force.x, out.wrench.torque.z) == (4.5, -0.25)
    j = JointState(name=["a", "b"], position=[0.1, 0.2])
    assert list(decode("sensor_msgs/msg/JointState", j).position) == [0.1, 0.2]
    s = StreamerStatus(state="PLAYING", buffer_fill=3, last_error="")
    assert decode("exucobot_interfaces/msg/StreamerStatus", s).buffer_fill == 3
    m = MbsState(sim_time=1.5)
    m.ode2 = [0.1, 0.2]
    assert list(decode("exucobot_interfaces/msg/MbsState", m).ode2) == [0.1, 0.2]
    r = ReferenceSample(sequence=7)
    assert decode("exucobot_interfaces/msg/ReferenceSample", r).sequence == 7


def test_type_names_normalise_and_bad_ones_are_named() -> None:
    assert normalise_type("geometry_msgs/Pose") == ("geometry_msgs", "Pose")
    assert schema_name("geometry_msgs/Pose") == "geometry_msgs/msg/Pose"
    with pytest.raises(MessageDefinitionError, match="'not a type'"):
        normalise_type("not a type")
    with pytest.raises(MessageDefinitionError, match="no definition of nope_msgs/msg/Thing"):
        expanded_definition("nope_msgs/msg/Thing")
