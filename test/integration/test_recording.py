"""The recorder between real processes: nothing lost at full load, finished on SIGINT/SIGTERM,
readable after SIGKILL, refuses an unwritable output; a recorded haptic session decodes back
to its types, carries rosbag2's metadata, and gives a report."""

from __future__ import annotations

import importlib
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.serialization import deserialize_message
from support.disks import tiny_tmpfs

from exucobot_bridge.harness.processes import BIN, NodeProcess, start_node
from exucobot_bridge.harness.session import SessionSpec, run_session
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


def test_an_unwritable_output_refuses_to_start(tmp_path):
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("")
    recorder = start_node("recorder", tmp_path, "-p", f"output:={blocker / 's.mcap'}",
                          params_file=None)
    code = recorder.popen.wait(60)
    log = recorder.log()
    assert code == 2 and "refusing to start" in log and "not_a_dir is not a directory" in log, log


@pytest.fixture(scope="module")
def recorded_session(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("recorded_session")
    spec = SessionSpec(duration_s=5.0, push_force_n=(5.0, 0.0, 0.0), push_start_s=1.0,
                       push_duration_s=0.3, record_to=run_dir / "session.mcap")
    result = run_session(spec, run_dir)
    assert result.recorder is not None and result.recorder.popen.returncode == 0, \
        result.recorder.log()
    return run_dir / "session.mcap", result


def test_every_recorded_message_decodes_back_to_its_type(recorded_session):
    path, _ = recorded_session
    scan = scan_recording(path)
    expected = {"/franka/ee_pose", "/franka/joint_states", "/franka/external_wrench",
                "/franka/commanded_twist", "/franka/status", "/exucobot/reference",
                "/exucobot/mbs_state"}
    assert expected <= set(scan.counts), scan.counts
    for m in iter_recording(path):
        package, kind, name = m.schema_name.split("/")
        msg_type = getattr(importlib.import_module(f"{package}.{kind}"), name)
        assert isinstance(deserialize_message(m.data, msg_type), msg_type)


def test_channels_carry_the_metadata_rosbag2_writes(recorded_session):
    path, _ = recorded_session
    scan = scan_recording(path)
    for topic, info in scan.channels.items():
        assert (info.message_encoding, info.schema_encoding) == ("cdr", "ros2msg"), topic
        assert info.metadata["topic_type_hash"].startswith("RIHS01_"), topic
        (qos,) = yaml.safe_load(info.metadata["offered_qos_profiles"])
        assert set(qos) == {"history", "depth", "reliability", "durability", "deadline",
                            "lifespan", "liveliness", "liveliness_lease_duration",
                            "avoid_ros_namespace_conventions"}, topic
    reliability = {t: yaml.safe_load(i.metadata["offered_qos_profiles"])[0]["reliability"]
                   for t, i in scan.channels.items()}
    assert reliability["/exucobot/reference"] == "best_effort"
    assert reliability["/franka/ee_pose"] == "reliable"


def test_the_report_runs_on_the_recording(recorded_session, tmp_path):
    path, _ = recorded_session
    done = subprocess.run([str(BIN / "exucobot-report"), str(path), "-o", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    for name in ("tracking", "buffer", "latency", "loop_period"):
        png = tmp_path / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    page = (tmp_path / "index.html").read_text()
    assert "delay_ms" in page and "tracking.png" in page
    # the metrics' values are checked on known data (test_report_cli.py); a real session's
    # delay depends on the machine's load: here only that the report computed one
    delay = float(next(x for x in done.stdout.splitlines() if "delay_ms" in x).split()[1])
    assert delay >= 0.0, done.stdout
