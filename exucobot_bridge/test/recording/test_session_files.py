"""MCAP files of the recording core: written, split, read back; broken files named as broken."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import WrenchStamped
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message, serialize_message
from support.disks import tiny_tmpfs

from exucobot_bridge.recording.errors import DiskFullError, RecordingFileError
from exucobot_bridge.recording.qos_yaml import OfferedQos, offered_qos_yaml
from exucobot_bridge.recording.session_reader import (
    iter_recording,
    require_topic,
    scan_recording,
)
from exucobot_bridge.recording.session_writer import ChannelSpec, SessionWriter, WriterConfig

TOPIC = "/franka/external_wrench"
SPEC = ChannelSpec(TOPIC, "geometry_msgs/msg/WrenchStamped",
                   offered_qos_yaml([OfferedQos(depth=10, deadline_ns=5_000_000)]),
                   "RIHS01_" + "ab" * 32)


def wrench_bytes(i: int) -> bytes:
    w = WrenchStamped()
    w.header.frame_id = "panda_link0"
    w.wrench.force.x = float(i)
    return serialize_message(w)


def write(path: Path, n: int, config: WriterConfig | None = None,
          dt_ns: int = 4_000_000) -> SessionWriter:
    writer = SessionWriter(path, config)
    writer.add_channel(SPEC)
    for i in range(n):
        t = 1_700_000_000_000_000_000 + i * dt_ns
        writer.write(TOPIC, t + 100_000, t, wrench_bytes(i))
    writer.close({"exucobot_recorder": {"note": "test"}})
    return writer


def test_file_is_in_the_ros2_profile_and_every_message_reads_back(tmp_path) -> None:
    path = tmp_path / "s.mcap"
    write(path, 500)
    with path.open("rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        (channel,) = summary.channels.values()
        schema = summary.schemas[channel.schema_id]
        assert (channel.topic, channel.message_encoding) == (TOPIC, "cdr")
        assert (schema.name, schema.encoding) == ("geometry_msgs/msg/WrenchStamped", "ros2msg")
        qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert qos[0]["depth"] == 10 and qos[0]["deadline"] == {"sec": 0, "nsec": 5_000_000}
        assert qos[0]["lifespan"] == {"sec": 9223372036, "nsec": 854775807}  # infinite
        assert channel.metadata["topic_type_hash"] == SPEC.type_hash
        assert summary.statistics.message_count == 500
        assert len(summary.chunk_indexes) > 1  # chunked (flushed every 0.5 s of log time)
    values = [deserialize_message(m.data, WrenchStamped).wrench.force.x
              for m in iter_recording(path)]
    assert values == [float(i) for i in range(500)]
    scan = scan_recording(path)
    assert scan.complete and scan.counts == {TOPIC: 500}
    assert scan.metadata["exucobot_recorder"] == {"note": "test"}


def test_split_by_size_and_by_duration_keeps_every_message(tmp_path) -> None:
    small = WriterConfig(chunk_size_bytes=2048, split_size_bytes=8 * 1024)
    files = write(tmp_path / "size.mcap", 2000, small).files
    assert len(files) > 2 and files[0].name == "size_0.mcap"
    assert sum(scan_recording(f).counts[TOPIC] for f in files) == 2000
    by_time = write(tmp_path / "time.mcap", 1000, WriterConfig(split_duration_ns=10**9)).files
    assert len(by_time) == 4  # 4 s of messages, 1 s per file
    counts = [scan_recording(f).counts[TOPIC] for f in by_time]
    assert sum(counts) == 1000 and counts[0] == 250


def test_unwritable_output_is_refused_naming_the_reason(tmp_path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(RecordingFileError, match="a_file is not a directory"):
        SessionWriter(blocker / "s.mcap")
    with pytest.raises(RecordingFileError, match="is a directory"):
        SessionWriter(tmp_path)


def test_truncated_corrupt_and_foreign_files_are_named(tmp_path) -> None:
    path = tmp_path / "s.mcap"
    write(path, 1000)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingFileError, match=r"cut.mcap is truncated.*messages were readable"):
        scan_recording(cut)
    partial = scan_recording(cut, allow_truncated=True)
    assert 0 < partial.counts[TOPIC] < 1000 and "truncated" in partial.problem
    broken = bytearray(data)
    first_chunk = data.index(b"\x06", 8)  # opcode of the first chunk record
    broken[first_chunk + 60: first_chunk + 80] = b"\xff" * 20
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(broken))
    with pytest.raises(RecordingFileError, match=r"bad.mcap is corrupt"):
        scan_recording(bad)
    text = tmp_path / "notes.mcap"
    text.write_text("not a recording\n" * 10)
    with pytest.raises(RecordingFileError, match="not an MCAP file"):
        scan_recording(text)
    with pytest.raises(RecordingFileError, match="no such file"):
        scan_recording(tmp_path / "missing.mcap")


def test_a_missing_topic_lists_what_the_file_has(tmp_path) -> None:
    path = tmp_path / "s.mcap"
    write(path, 10)
    scan = scan_recording(path)
    with pytest.raises(Exception, match=r"has no topic /franka/ee_pose \(topics: "
                                        r"/franka/external_wrench\)"):
        require_topic(scan, "/franka/ee_pose")
    with pytest.raises(Exception, match="has type 'geometry_msgs/msg/WrenchStamped', expected"):
        require_topic(scan, TOPIC, "geometry_msgs/msg/PoseStamped")


@pytest.fixture
def tiny_disk(tmp_path):
    with tiny_tmpfs(tmp_path / "disk") as mount:
        yield mount


def test_full_disk_stops_with_a_message_and_leaves_a_readable_file(tiny_disk) -> None:
    path = tiny_disk / "s.mcap"
    writer = SessionWriter(path, WriterConfig(compression="none", chunk_size_bytes=4096))
    writer.add_channel(SPEC)
    with pytest.raises(DiskFullError, match=r"disk full writing .*s.mcap"):
        for i in range(200_000):
            writer.write(TOPIC, i * 1_000_000, i * 1_000_000, wrench_bytes(i))
    writer.abandon()
    partial = scan_recording(path, allow_truncated=True)
    assert partial.counts[TOPIC] > 100 and not partial.complete
