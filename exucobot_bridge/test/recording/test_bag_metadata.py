"""The `rosbag2` metadata record of every written file, judged by what rosbag2's (Jazzy)
BagMetadata decoder reads from it (rosbag2_storage yaml.hpp, mcap_storage.cpp read_metadata):
without it rosbag2 assumes version 8 and cannot parse the version-9 QoS policy names."""

from __future__ import annotations

import pytest
import yaml

from exucobot_bridge.recording.bag_metadata import TopicCount, rosbag2_metadata
from exucobot_bridge.recording.session_reader import scan_recording
from exucobot_bridge.recording.session_writer import WriterConfig
from recording.test_session_files import SPEC, TOPIC, write

T0 = 1_700_000_000_000_000_000 + 100_000  # write()'s first log time, ns


def decoded(record: dict[str, str]) -> dict:
    """What rosbag2 requires of `serialized_metadata` for its version (KeyError if missing)."""
    bag = yaml.safe_load(record["serialized_metadata"])
    version = bag["version"]
    out = {k: bag[k] for k in ("version", "storage_identifier", "message_count",
                               "topics_with_message_count", "relative_file_paths")}
    out["duration_ns"] = bag["duration"]["nanoseconds"]
    out["start_ns"] = bag["starting_time"]["nanoseconds_since_epoch"]
    if version >= 3:
        out["compression"] = (bag["compression_format"], bag["compression_mode"])
    if version >= 5:
        out["files"] = [(f["path"], f["starting_time"]["nanoseconds_since_epoch"],
                         f["duration"]["nanoseconds"], f["message_count"]) for f in bag["files"]]
    if version >= 6:
        assert isinstance(bag["custom_data"], dict)
    if version >= 8:
        out["ros_distro"] = bag["ros_distro"]
    for t in bag["topics_with_message_count"]:
        meta = t["topic_metadata"]
        assert {"name", "type", "serialization_format", "offered_qos_profiles",
                "type_description_hash"} <= meta.keys()
        assert isinstance(meta["offered_qos_profiles"], str)  # a YAML string, as on channels
    return out


def test_every_file_carries_the_record_rosbag2_reads_its_version_from(tmp_path):
    path = tmp_path / "s.mcap"
    write(path, 500)
    scan = scan_recording(path)
    bag = decoded(scan.metadata["rosbag2"])
    assert bag["version"] == 9 and bag["storage_identifier"] == "mcap"
    assert bag["message_count"] == 500 == scan.counts[TOPIC]
    assert bag["start_ns"] == T0 and bag["duration_ns"] == 499 * 4_000_000
    assert bag["relative_file_paths"] == ["s.mcap"]
    assert bag["files"] == [("s.mcap", T0, 499 * 4_000_000, 500)]
    assert bag["compression"] == ("", "")  # chunk compression is not message compression
    assert bag["ros_distro"] == "jazzy"
    (topic,) = bag["topics_with_message_count"]
    assert topic["message_count"] == 500
    meta = topic["topic_metadata"]
    assert (meta["name"], meta["type"], meta["serialization_format"]) == (
        TOPIC, "geometry_msgs/msg/WrenchStamped", "cdr")
    assert meta["offered_qos_profiles"] == SPEC.offered_qos_profiles
    assert meta["type_description_hash"] == SPEC.type_hash
    # version 9 policy names, the reason the record must be there
    assert yaml.safe_load(meta["offered_qos_profiles"])[0]["reliability"] == "reliable"
    assert scan.metadata["exucobot_recorder"] == {"note": "test"}  # the caller's record too


def test_each_split_file_has_its_own_counts(tmp_path):
    files = write(tmp_path / "d.mcap", 1000, WriterConfig(split_duration_ns=1_000_000_000)).files
    assert len(files) >= 3
    total = 0
    for path in files:
        scan = scan_recording(path)
        bag = decoded(scan.metadata["rosbag2"])
        assert bag["relative_file_paths"] == [path.name]
        assert bag["message_count"] == scan.counts[TOPIC] > 0
        assert bag["duration_ns"] < 1_000_000_000
        total += bag["message_count"]
    assert total == 1000


def test_a_file_without_messages_has_a_zero_duration():
    record = rosbag2_metadata("e.mcap", 0, 0, [TopicCount("/a", "std_msgs/msg/String", "", "",
                                                          0)])
    bag = decoded(record)
    assert bag["message_count"] == 0 and bag["duration_ns"] == 0
    assert record["ROS_DISTRO"] == "jazzy"


def test_times_out_of_order_are_refused():
    with pytest.raises(ValueError, match="end_ns 1 before start_ns 2"):
        rosbag2_metadata("x.mcap", 2, 1, [])
