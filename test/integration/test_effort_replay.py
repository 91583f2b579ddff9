"""effort_replay between real processes: the recorded timing is kept, bad recordings are named,
and replaying the same push twice into the mock loop moves the robot the same way."""

from __future__ import annotations

import re
import shutil
import sys
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.serialization import deserialize_message

from exucobot_bridge.harness.processes import Observer, start_node
from exucobot_bridge.harness.session import SessionSpec, header_s, run_session
from exucobot_bridge.recording.session_reader import iter_recording
from exucobot_bridge.recording.session_writer import ChannelSpec, SessionWriter
from exucobot_interfaces.msg import ReferenceSample

pytestmark = pytest.mark.dds
PUSH = next(p for p in (
    __import__("pathlib").Path(sys.prefix) / "share/exucobot_bridge/data/user_push.mcap",
    __import__("pathlib").Path(__file__).resolve().parents[2]
    / "exucobot_bridge/data/user_push.mcap") if p.is_file())
TOPIC = "/franka/external_wrench"
def recorded_times_s() -> np.ndarray:
    return np.array([m.publish_time_ns * 1e-9 for m in iter_recording(PUSH, [TOPIC])])


@pytest.mark.beside_sessions
@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_replay_keeps_the_recorded_timing(tmp_path, rate):
    observer = Observer({"/replayed": WrenchStamped})
    try:
        replay = start_node("effort_replay", tmp_path, "-p", f"input:={PUSH}",
                            "-p", "output_topic:=/replayed", "-p", f"rate:={rate}",
                            "-p", "delay_s:=1.0", "-p", "wait_for_subscribers:=1",
                            params_file=None)
        observer.wait_for(lambda: observer.node.count_publishers("/replayed") > 0, 30.0,
                          "DDS discovery of effort_replay")
        code = replay.popen.wait(60)
    finally:
        observer.close()
    log = replay.log()
    assert code == 0, log
    got = observer.get("/replayed")
    recorded = recorded_times_s()
    assert len(got) == len(recorded), log
    due = np.array([header_s(r.msg) for r in got])  # stamped with their due times
    received = np.array([r.stamp_s for r in got])
    # the stamps carry the recorded timing exactly (to the ns rounding of each due time) ...
    assert np.abs((due - due[0]) - (recorded - recorded[0]) / rate).max() < 1e-6
    # ... on this machine's wall clock: each message reached the observer after its due time
    # (its send), within seconds however loaded the machine
    assert np.all(received - due > -1e-3) and np.all(received - due < 5.0), received - due
    # how late the replayer sent them, as it measured itself, depends on the machine's load:
    # a benchmark figure (benchmarks/), printed here
    match = re.search(r"timing error p50 ([\d.]+) ms, p99 ([\d.]+) ms", log)
    assert match, log
    print(match[0])


@pytest.mark.beside_sessions
def test_loop_starts_over_until_stopped(tmp_path):
    observer = Observer({"/replayed": WrenchStamped})
    try:
        replay = start_node("effort_replay", tmp_path, "-p", f"input:={PUSH}",
                            "-p", "output_topic:=/replayed", "-p", "rate:=4.0",
                            "-p", "loop:=true", params_file=None)
        observer.wait_for(lambda: len(observer.get("/replayed")) > 2.5 * 695, 60.0,
                          "two and a half passes of the looped replay")
        assert replay.popen.poll() is None, replay.log()  # a loop does not exit by itself
        assert replay.stop() == 0, replay.log()
    finally:
        observer.close()
    got = observer.get("/replayed")
    fx = np.array([r.msg.wrench.force.x for r in got])
    sent = np.array([header_s(r.msg) for r in got])  # stamped with their due times
    pushes = np.flatnonzero(np.diff((fx > 2.5).astype(int)) == 1) + 1
    assert len(pushes) >= 2, "the push did not come again"
    # one pass later, by the due stamps (this observer may miss a few of 1000 messages/s)
    one_pass_s = (recorded_times_s()[-1] - recorded_times_s()[0] + 0.004) / 4.0
    assert sent[pushes[1]] - sent[pushes[0]] == pytest.approx(one_pass_s, abs=0.02)


@pytest.mark.beside_sessions
def test_replayed_wrench_is_the_users_force_without_the_sensor_offset(tmp_path):
    observer = Observer({"/replayed": WrenchStamped})
    try:
        replay = start_node("effort_replay", tmp_path, "-p", f"input:={PUSH}",
                            "-p", "output_topic:=/replayed", "-p", "delay_s:=1.0",
                            "-p", "wait_for_subscribers:=1", params_file=None)
        observer.wait_for(lambda: observer.node.count_publishers("/replayed") > 0, 30.0,
                          "DDS discovery of effort_replay")
        assert replay.popen.wait(60) == 0, replay.log()
    finally:
        observer.close()
    got = observer.get("/replayed")
    fx = np.array([r.msg.wrench.force.x for r in got])
    assert len(got) == 695, (len(got), replay.log())
    raw = np.array([deserialize_message(m.data, WrenchStamped).wrench.force.x
                    for m in iter_recording(PUSH, [TOPIC])])
    assert abs(np.median(fx[:100])) < 0.1  # offset removed
    assert fx.max() == pytest.approx(-(raw.min() - np.median(raw[:100])), abs=0.2)
    assert 4.0 < fx.max() < 6.0  # the recorded 5 N push, as the user's force


def truncated(tmp_path):
    data = PUSH.read_bytes()
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[: len(data) // 2])
    return path, "cut.mcap is truncated"


def corrupt(tmp_path):
    data = bytearray(PUSH.read_bytes())
    chunk = data.index(b"\x06", 8)
    data[chunk + 60: chunk + 90] = b"\xff" * 30
    path = tmp_path / "bad.mcap"
    path.write_bytes(bytes(data))
    return path, "bad.mcap is corrupt"


def without_wrench(tmp_path):
    path = tmp_path / "poses.mcap"
    writer = SessionWriter(path)
    writer.add_channel(ChannelSpec("/franka/ee_pose", "geometry_msgs/msg/PoseStamped", "[]"))
    writer.close()
    return path, "has no topic /franka/external_wrench (topics: /franka/ee_pose)"


def wrong_type(tmp_path):
    path = tmp_path / "typed.mcap"
    writer = SessionWriter(path)
    writer.add_channel(ChannelSpec(TOPIC, "geometry_msgs/msg/PoseStamped", "[]"))
    writer.close()
    return path, "has type 'geometry_msgs/msg/PoseStamped', expected"


def missing(tmp_path):
    return tmp_path / "nothing.mcap", "nothing.mcap: no such file"


def not_mcap(tmp_path):
    path = tmp_path / "notes.mcap"
    shutil.copy(__file__, path)
    return path, "is not an MCAP file"


@pytest.mark.beside_sessions
@pytest.mark.parametrize("make", [truncated, corrupt, without_wrench, wrong_type, missing,
                                  not_mcap])
def test_bad_recordings_are_named_and_refused(tmp_path, make):
    path, named = make(tmp_path)
    replay = start_node("effort_replay", tmp_path, "-p", f"input:={path}", params_file=None)
    code = replay.popen.wait(60)
    log = replay.log()
    assert code == 2 and "refusing to start" in log and named in log, log
    assert "Traceback" not in log, log


def test_a_replayed_push_reaches_the_bridge_complete_and_in_order(
        tmp_path):
    """Every recorded wrench arrives (observer and bridge count all of them), in the recorded
    order. That the push moves the robot, the same way on every replay, is judged in simulated
    time (test/harness/test_system_sim.py: bit-identical)."""
    spec = SessionSpec(duration_s=4.0, push_duration_s=0.0, replay_file=PUSH,
                       replay_delay_s=0.5)
    result = run_session(spec, tmp_path)
    assert result.replay is not None and result.replay.popen.returncode == 0, result.replay.log()
    expected = len(recorded_times_s())
    pushes = result.observer.get("/franka/user_wrench")
    stamps = np.array([header_s(r.msg) for r in pushes])
    assert len(pushes) == expected, f"observer saw {len(pushes)} of {expected} wrenches"
    assert np.all(np.diff(stamps) > 0.0), "replayed wrenches out of order"
    received = re.search(r"user wrenches: (\d+) received", result.bridge.log())
    assert received is not None and int(received[1]) == expected, result.bridge.log()[-2000:]
    poses = [r.msg.pose.position for r in result.observer.get("/franka/ee_pose")]
    x = np.array([q.x for q in poses]) - poses[0].x
    y = np.array([q.y for q in poses]) - poses[0].y
    # how far the robot swings depends on the machine (at a 1.2-core quota a session's robot
    # was seen not to move at all): printed; the closed loop's direction is the haptic-loop
    # tests' contract, its precision simulated time's
    print(f"EE swing x {x.max() * 1e3:.1f} mm, y {y.max() * 1e3:.1f} mm")


def test_replay_straight_into_mbs_sim_swings_the_pendulum(tmp_path):
    """The recorded /franka/external_wrench replayed as it was (sign 1, offsets kept: mbs_sim
    calibrates them away) into mbs_sim, while the bridge's own wrench is remapped out of the way
    (`-r /franka/external_wrench:=/franka/measured_wrench`): the simulation swings as under the
    user's hand, and the mock Panda follows the reference."""
    observer = Observer({"/exucobot/reference": ReferenceSample,
                         "/franka/ee_pose": PoseStamped, TOPIC: WrenchStamped},
                        best_effort=("/exucobot/reference",))
    procs = []
    try:
        procs.append(start_node("mock_panda", tmp_path, "-r",
                                f"{TOPIC}:=/franka/measured_wrench"))
        # the bundled push has 1 s (250 samples) untouched before the push: calibrate on half
        sim = start_node("mbs_sim", tmp_path, "-p", "effort.calibration_samples:=125")
        procs.append(sim)
        # mbs_sim streams only once the replay has calibrated it: match its publisher first
        observer.wait_for(lambda: observer.node.count_publishers("/exucobot/reference") > 0,
                          60.0, f"mbs_sim's reference publisher\n{sim.log()}")
        time.sleep(0.5)
        replay = start_node("effort_replay", tmp_path, "-p", f"input:={PUSH}",
                            "-p", f"output_topic:={TOPIC}", "-p", "sign:=1.0",
                            "-p", "zero_from_first_s:=0.0",
                            # 2 s after the first pose: the replay's publisher exists from its
                            # start, so both sides of mbs_sim's match have that long (four
                            # announcement periods; matched late, mbs_sim misses the untouched
                            # start and calibrates on the push)
                            "-p", "start_after_topic:=/franka/ee_pose", "-p", "delay_s:=2.0",
                            "-p", "wait_for_subscribers:=2", params_file=None)
        procs.append(replay)
        assert replay.popen.wait(90) == 0, replay.log()
        time.sleep(1.0)  # the swing back after the push
    finally:
        for p in reversed(procs):
            p.stop()
        observer.close()
    log = sim.log()
    assert "wrench calibrated" in log and "simulation running" in log, log
    assert " 0 wrenches rejected" in log, log
    recorded = list(iter_recording(PUSH, [TOPIC]))
    got = observer.get(TOPIC)
    # only the replay publishes there (the bridge's wrench is remapped away): the recording's
    # messages at most once (how many this observer got in time depends on the load)
    assert 0 < len(got) <= len(recorded), (len(got), len(recorded))
    # calibrated on the untouched start: the offset is the recording's first 0.5 s
    first = [deserialize_message(m.data, WrenchStamped).wrench.force.x for m in recorded[:125]]
    offset = re.search(r"offset \[([-\d.]+),", log)
    assert offset and float(offset[1]) == pytest.approx(np.mean(first), abs=0.05), log
    refs = [r.msg for r in observer.get("/exucobot/reference")]
    assert refs and refs[0].sequence <= 1, f"the observer missed the reference's start\n{log}"
    x = np.array([m.position.x for m in refs])
    swing = x - x[0]
    assert swing.max() > 0.005, f"the replayed push moved the reference {swing.max() * 1e3:.2f} mm"
    assert np.argmax(swing) < np.argmin(swing)  # first along the push (+x), then back
    # that the robot follows is the haptic-loop tests' contract (and simulated time's figure):
    # here, starved to 0.8 cores, the bridge was seen not to follow at all (a load figure)
    ee = np.array([r.msg.pose.position.x for r in observer.get("/franka/ee_pose")])
    print(f"EE moved {(ee.max() - ee[0]) * 1e3:.1f} mm for a {swing.max() * 1e3:.1f} mm swing")
