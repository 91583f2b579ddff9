"""The recorder between real processes: nothing lost at full load, finished on SIGINT/SIGTERM,
readable after SIGKILL, refuses an unwritable output. (The recording of a haptic session:
test_haptic_loop.py records its session and checks the file.)"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from support.disks import tiny_tmpfs

from exucobot_bridge.harness.processes import NodeProcess, start_node
from exucobot_bridge.recording.errors import RecordingFileError
from exucobot_bridge.recording.session_reader import iter_recording, scan_recording

pytestmark = pytest.mark.dds
SUPPORT = Path(__file__).resolve().parents[1] / "support"


def start_load(log_dir: Path, duration_s: float) -> NodeProcess:
    log = log_dir / "load.log"
    popen = subprocess.Popen([sys.executable, str(SUPPORT / "sequenced_publisher.py"),
                              "--duration", str(duration_s)],
                             stdout=log.open("w"), stderr=subprocess.STDOUT)
    return NodeProcess("sequenced_publisher", popen, log)


def wait_for_log(proc: NodeProcess, text: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if text in proc.log():
            return
        if proc.popen.poll() is not None:
            break
        time.sleep(0.1)
    raise AssertionError(f"{proc.name} did not log {text!r} in {timeout_s} s:\n{proc.log()}")


def sequence_numbers(path: Path, topic: str, msg_type: type, **kw) -> list[int]:
    return [int(deserialize_message(m.data, msg_type).header.frame_id)
            for m in iter_recording(path, [topic], **kw)]


def published(load: NodeProcess) -> dict[str, int]:
    line = next(x for x in load.log().splitlines() if x.startswith("published"))
    return {k: int(v) for k, v in (kv.split("=") for kv in line.split()[1:])}


def test_nothing_is_lost_at_full_load_with_the_bridge_publishing_its_pose_at_1khz(tmp_path):
    out = tmp_path / "load.mcap"
    recorder = start_node("recorder", tmp_path, "-p", f"output:={out}", params_file=None)
    bridge = start_node("mock_panda", tmp_path, "-p", "pose_rate_hz:=1000.0")
    load = start_load(tmp_path, duration_s=5.0)
    try:
        wait_for_log(load, "published", 90.0)
    finally:
        load.stop()
        bridge.stop()
        assert recorder.stop(timeout_s=30.0) == 0, recorder.log()
    sent = published(load)
    assert sequence_numbers(out, "/load/pose", PoseStamped) == list(range(sent["pose"]))
    assert sequence_numbers(out, "/load/wrench", WrenchStamped) == list(range(sent["wrench"]))
    scan = scan_recording(out)
    counts = scan.metadata["exucobot_recorder"]
    for topic in scan.counts:
        assert counts[f"received:{topic}"] == counts[f"written:{topic}"] == str(
            scan.counts[topic]), topic
    # the bridge's pose is part of the load; how much of the asked-for 1 kHz its timer delivers
    # depends on the machine (a benchmark: recording.json): the numbered load above is what
    # judges completeness
    assert scan.counts["/franka/ee_pose"] > 0, scan.counts
    assert "lost 0" in recorder.log()


@pytest.mark.beside_sessions
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_sigint_and_sigterm_finish_the_file(tmp_path, sig):
    out = tmp_path / "s.mcap"
    recorder = start_node("recorder", tmp_path, "-p", f"output:={out}", params_file=None)
    load = start_load(tmp_path, duration_s=1.0)
    try:
        wait_for_log(load, "published", 90.0)
    finally:
        load.stop()
    code = recorder.stop(sig, timeout_s=30.0)
    assert code == 0, recorder.log()
    scan = scan_recording(out)
    assert scan.complete and scan.counts["/load/pose"] == published(load)["pose"]


@pytest.mark.beside_sessions
def test_after_sigkill_the_flushed_chunks_stay_readable(tmp_path):
    out = tmp_path / "s.mcap"
    recorder = start_node("recorder", tmp_path, "-p", f"output:={out}",
                          "-p", "flush_period_s:=0.2", params_file=None)
    load = start_load(tmp_path, duration_s=30.0)
    try:
        wait_for_log(load, "publishing", 90.0)
        time.sleep(3.0)
        recorder.popen.kill()
        recorder.popen.wait(10)
    finally:
        load.stop()
    with pytest.raises(RecordingFileError, match=r"s.mcap is truncated"):
        scan_recording(out)
    seqs = sequence_numbers(out, "/load/pose", PoseStamped, allow_truncated=True)
    # what was flushed before the kill reads back, in order, from the first message on
    assert len(seqs) > 0 and seqs == list(range(len(seqs)))


@pytest.mark.beside_sessions
def test_a_full_disk_stops_the_recorder_with_a_message_and_a_readable_file(tmp_path):
    with tiny_tmpfs(tmp_path / "disk", "256k") as disk:
        out = disk / "s.mcap"
        recorder = start_node("recorder", tmp_path, "-p", f"output:={out}",
                              "-p", "compression:=none", "-p", "flush_period_s:=0.1",
                              params_file=None)
        load = start_load(tmp_path, duration_s=20.0)
        try:
            code = recorder.popen.wait(90)
        finally:
            load.stop()
            recorder.stop()
        log = recorder.log()
        assert code == 1 and "recording stopped: disk full writing" in log, log
        seqs = sequence_numbers(out, "/load/pose", PoseStamped, allow_truncated=True)
        assert len(seqs) > 100 and seqs == list(range(len(seqs)))


@pytest.mark.beside_sessions
def test_an_unwritable_output_refuses_to_start(tmp_path):
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("")
    recorder = start_node("recorder", tmp_path, "-p", f"output:={blocker / 's.mcap'}",
                          params_file=None)
    code = recorder.popen.wait(60)
    log = recorder.log()
    assert code == 2 and "refusing to start" in log and "not_a_dir is not a directory" in log, log


def _channel_qos(path: Path) -> dict[str, str]:
    from mcap.reader import make_reader
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return {c.topic: c.metadata.get("offered_qos_profiles", "") for c in summary.channels.values()}


def test_the_session_topics_are_subscribed_from_the_start_and_a_later_node_is_recorded_whole(
        tmp_path):
    """Before any publisher exists the recorder has a subscription on every session topic
    (nodes/session_topics.py), as reliable as their publishers are; a node started after it is
    matched on discovery and recorded from its first message, its channel carrying the QoS the
    graph reports of it, not the table's. A publisher of another reliability
    than the table's gets a subscription that matches it, logged by topic."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from exucobot_bridge.harness.processes import Observer
    from exucobot_bridge.nodes.session_topics import SESSION_TOPICS

    out = tmp_path / "late.mcap"
    observer = Observer({})
    recorder = start_node("recorder", tmp_path, "-p", f"output:={out}", params_file=None)
    try:
        wait_for_log(recorder, "subscribed before their publishers", 90.0)
        for entry in SESSION_TOPICS:
            observer.wait_for(lambda t=entry.topic: observer.node.count_subscribers(t) == 1,
                              30.0, f"the recorder's subscription on {entry.topic}")
            (info,) = observer.node.get_subscriptions_info_by_topic(entry.topic)
            assert info.topic_type == entry.type_name, info
            assert info.qos_profile.reliability == entry.offered_qos.reliability, entry.topic
            assert observer.node.count_publishers(entry.topic) == 0
        late = subprocess.Popen(
            [sys.executable, str(SUPPORT / "sequenced_publisher.py"), "--duration", "1.0",
             "--pose-topic", "/franka/ee_pose", "--wrench-topic", "/franka/user_wrench"],
            stdout=(tmp_path / "late.log").open("w"), stderr=subprocess.STDOUT)
        load = NodeProcess("sequenced_publisher", late, tmp_path / "late.log")
        try:
            wait_for_log(load, "published", 90.0)
        finally:
            load.stop()
        # the table says reliable; a best-effort publisher of the topic gets a subscription
        # that matches it
        joints_pub = observer.node.create_publisher(
            JointState, "/franka/joint_states",
            QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        wait_for_log(recorder, "topic /franka/joint_states: its publishers offer "
                               "['sensor_msgs/msg/JointState'] ['best_effort']", 30.0)
        observer.wait_for(lambda: joints_pub.get_subscription_count() == 1, 30.0,
                          "the recorder's subscription matching the best-effort publisher")
        for k in range(20):
            msg = JointState()
            msg.header.frame_id = str(k)
            joints_pub.publish(msg)
            time.sleep(0.02)
        time.sleep(0.5)
    finally:
        observer.close()
        assert recorder.stop(timeout_s=30.0) == 0, recorder.log()
    sent = published(load)
    assert sequence_numbers(out, "/franka/ee_pose", PoseStamped) == list(range(sent["pose"]))
    assert sequence_numbers(out, "/franka/user_wrench", WrenchStamped) == list(
        range(sent["wrench"]))
    qos = _channel_qos(out)
    # what the graph reports of the publisher (discovery carries no history: 'unknown', as
    # rosbag2 records it too), not the table's keep last 10
    assert "history: unknown" in qos["/franka/ee_pose"], qos["/franka/ee_pose"]
    assert "reliability: best_effort" in qos["/franka/joint_states"], qos
    assert len(sequence_numbers(out, "/franka/joint_states", JointState)) > 0
    # session topics nobody published have no channel
    assert "/exucobot/reference" not in qos and "/franka/status" not in qos, sorted(qos)
