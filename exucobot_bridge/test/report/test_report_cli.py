"""exucobot-report on synthetic recordings with known answers, and on broken ones."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from geometry_msgs.msg import PoseStamped, WrenchStamped
from mcap.writer import Writer
from rclpy.serialization import serialize_message

from exucobot_bridge.recording.session_writer import ChannelSpec, SessionWriter
from exucobot_bridge.report.cli import main
from exucobot_interfaces.msg import ReferenceSample, StreamerStatus

T0_NS = 1_800_000_000_000_000_000
LAG_S = 0.030
TOPICS = {"/exucobot/reference": "exucobot_interfaces/msg/ReferenceSample",
          "/franka/ee_pose": "geometry_msgs/msg/PoseStamped",
          "/franka/external_wrench": "geometry_msgs/msg/WrenchStamped",
          "/franka/status": "exucobot_interfaces/msg/StreamerStatus"}


def stamp(msg, t_ns: int) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)


def x_of(t_s: float) -> float:
    return 0.3 + 0.02 * math.sin(2 * math.pi * 0.7 * t_s)


def synthetic_session(path: Path, topics: dict[str, str] = TOPICS, seconds: float = 4.0) -> None:
    """Reference at 200 Hz, the end effector following it LAG_S later at 100 Hz, a 5 N push,
    status at 10 Hz with two underruns; receipt 2 ms after each reference stamp."""
    writer = SessionWriter(path)
    for topic, type_name in topics.items():
        writer.add_channel(ChannelSpec(topic, type_name, "[]"))
    events = []
    for i in range(int(seconds * 200)):
        t_ns = T0_NS + i * 5_000_000
        r = ReferenceSample(sequence=i + 1, duration=0.005)
        stamp(r, t_ns)
        r.position.x, r.position.z = x_of(i * 0.005), 0.5
        events.append(("/exucobot/reference", t_ns + 2_000_000, t_ns, r))
    for i in range(int(seconds * 100)):
        t_ns = T0_NS + i * 10_000_000
        p = PoseStamped()
        stamp(p, t_ns)
        p.pose.position.x, p.pose.position.z = x_of(i * 0.01 - LAG_S), 0.5
        events.append(("/franka/ee_pose", t_ns, t_ns, p))
    for i in range(int(seconds * 250)):
        t_ns = T0_NS + i * 4_000_000
        w = WrenchStamped()
        stamp(w, t_ns)
        w.wrench.force.x = -5.0 if 1.0 <= i * 0.004 < 1.3 else 0.0
        events.append(("/franka/external_wrench", t_ns, t_ns, w))
    for i in range(int(seconds * 10)):
        t_ns = T0_NS + i * 100_000_000
        s = StreamerStatus(state="PLAYING", buffer_fill=4, buffer_target=4,
                           underruns=0 if i < 20 else 2, loop_period_p99=0.0012,
                           loop_period_max=0.002, loop_period_mean=0.001,
                           loop_period_histogram_bin_s=1e-4)
        hist = [0] * 200
        hist[9] = 200  # 200 periods of 0.9-1.0 ms per window, 1 of 2.5 ms: p99 1.0 ms
        hist[25] = 1
        hist[199] = 1 if i == 7 else 0  # one stall in the whole session
        s.loop_period_histogram = hist
        stamp(s, t_ns)
        events.append(("/franka/status", t_ns, t_ns, s))
    for topic, log_ns, pub_ns, msg in sorted(events, key=lambda e: e[1]):
        if topic in topics:
            writer.write(topic, log_ns, pub_ns, serialize_message(msg))
    writer.close()


def run(args: list[str], capsys) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def metric(stdout: str, name: str) -> float:
    return float(next(line for line in stdout.splitlines() if line.split()[0] == name).split()[1])


def test_metrics_recover_the_known_delay_latency_force_and_underruns(tmp_path, capsys) -> None:
    path = tmp_path / "s.mcap"
    synthetic_session(path)
    code, out, err = run([path, "-o", tmp_path / "r"], capsys)
    assert code == 0, err
    assert metric(out, "delay_ms") == pytest.approx(LAG_S * 1e3, abs=1.0)
    assert metric(out, "rms_tracking_error_mm") < 0.05
    assert metric(out, "sample_latency_p50_ms") == pytest.approx(2.0, abs=0.01)
    assert metric(out, "peak_force_n") == pytest.approx(5.0)
    assert metric(out, "underruns_while_playing") == 2.0
    assert metric(out, "sample_rate_hz") == pytest.approx(200.0, rel=1e-3)
    assert metric(out, "loop_period_p99_ms") == pytest.approx(1.0)  # from every period
    assert metric(out, "loop_periods_over_19_9ms") == 1.0
    for name in ("tracking", "buffer", "latency", "loop_period"):
        assert (tmp_path / "r" / f"{name}.png").stat().st_size > 10_000
    assert "index.html" in out


def test_progress_bar_is_shown_when_asked(tmp_path, capsys) -> None:
    path = tmp_path / "s.mcap"
    synthetic_session(path, seconds=6.0)
    code, _out, err = run([path, "-o", tmp_path / "r", "--progress"], capsys)
    assert code == 0 and "reading s.mcap" in err and "msg" in err, err


def test_a_file_without_the_wrench_topic_is_named(tmp_path, capsys) -> None:
    path = tmp_path / "s.mcap"
    synthetic_session(path, {k: v for k, v in TOPICS.items() if "wrench" not in k})
    code, _out, err = run([path], capsys)
    assert code == 1 and "has no topic /franka/external_wrench" in err, err


def test_truncated_is_refused_unless_allowed(tmp_path, capsys) -> None:
    path = tmp_path / "s.mcap"
    synthetic_session(path)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.8)])
    code, _out, err = run([cut], capsys)
    assert code == 1 and "cut.mcap is truncated" in err and "--allow-truncated" in err, err
    code, _out, err = run([cut, "--allow-truncated", "-o", tmp_path / "r"], capsys)
    assert code == 0, err
    assert "truncated" in (tmp_path / "r" / "index.html").read_text()


def test_an_unknown_message_type_is_named(tmp_path, capsys) -> None:
    path = tmp_path / "s.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2")
        sid = writer.register_schema("foo_msgs/msg/Bar", "ros2msg", b"float64 x\n")
        cid = writer.register_channel("/franka/external_wrench", "cdr", sid)
        writer.add_message(cid, 1, b"\x00\x01\x00\x00" + bytes(8), 1)
        writer.finish()
    code, _out, err = run([path], capsys)
    assert code == 1 and "type 'foo_msgs/msg/Bar', expected" in err, err


def test_a_foreign_file_is_named(tmp_path, capsys) -> None:
    path = tmp_path / "s.mcap"
    path.write_bytes(b"PK\x03\x04 not an mcap at all" * 20)
    code, _out, err = run([path], capsys)
    assert code == 1 and "is not an MCAP file" in err, err
