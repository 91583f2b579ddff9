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

from exucobot_bridge.analysis.replay_comparison import replay_difference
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
COMPARED_AFTER_ONSET_S = 3.5  # the replay-twice test compares this long after the onset
ALIGN_S = 0.05  # and refines the onsets' alignment within this (analysis/replay_comparison.py)
# A session in which a replayed wrench reached the bridge more than REPLAY_LATE_WORST_MS after
# it was due (its stamp + the user-wrench delay; the loop then applies it at once, late) is
# disturbed. (Before the replay stamped the due times, the replayer's own lateness was judged,
# at the same 20 ms: starved to a 1.4-core CPU quota, every attempt was 26-31 ms late at worst
# and the test refused to compare, 2026-12-13.)
REPLAY_LATE_WORST_MS = 20.0
# The replay-twice test judges that a replay repeats, not its latency, so its bridge has more
# slack than the haptic default: a 300 ms user-wrench delay instead of 50 ms (with the whole
# suite starved to a 1.2-core quota the bridge's node took the wrenches up to 233 ms after their
# stamps; 300 ms of 250 Hz wrenches fit the 256-slot ring) and a 100 ms jitter buffer instead
# of 20 ms (starved to 1.4 cores, 12 underruns per session put two replays 5.25 mm apart;
# with 100 ms: 1-2 underruns, 2.56 and 3.22 mm in two such runs, 0.59 mm idle; 2026-12-14).
REPLAY_BRIDGE_ARGS = ("-p", "user_wrench_delay_s:=0.3", "-p", "streamer.target_fill:=20",
                      "-p", "streamer.capacity:=64")
REPLAY_MISSED_MAX = 5  # the observer or the bridge missing more replayed wrenches: disturbed
# Both replays meet the same deadband: calibrated, the threshold (max - min) * 10 of each run's
# 250 noisy calibration samples varied 0.91-1.44 N on y and 1.04-1.24 N on x between six runs,
# which let 0.6-1.1 N of the push's 2 N on y through: up to 4.5 mm apart on y from that alone.
# These are the values the calibration gives on average with the mock's default noise.
SAME_DEADBAND = ("-p", "effort.deadband_threshold:=[1.1, 1.1, 1.1, 0.17, 0.17, 0.17]")


def recorded_times_s() -> np.ndarray:
    return np.array([m.publish_time_ns * 1e-9 for m in iter_recording(PUSH, [TOPIC])])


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
    # how late the replayer sent them, as it measured itself; bound generous for a loaded
    # 2-core machine, the benchmark states the measured figure
    match = re.search(r"timing error p50 ([\d.]+) ms, p99 ([\d.]+) ms", log)
    assert match and float(match[2]) < 20.0, log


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


@pytest.mark.parametrize("make", [truncated, corrupt, without_wrench, wrong_type, missing,
                                  not_mcap])
def test_bad_recordings_are_named_and_refused(tmp_path, make):
    path, named = make(tmp_path)
    replay = start_node("effort_replay", tmp_path, "-p", f"input:={path}", params_file=None)
    code = replay.popen.wait(60)
    log = replay.log()
    assert code == 2 and "refusing to start" in log and named in log, log
    assert "Traceback" not in log, log


def ee_after_replay_start(result) -> tuple[np.ndarray, np.ndarray]:
    pushes = result.observer.get("/franka/user_wrench")
    assert pushes, "no replayed wrench reached the observer"
    t0 = header_s(pushes[0].msg)
    poses = result.observer.get("/franka/ee_pose")
    t = np.array([header_s(r.msg) for r in poses]) - t0
    p = np.array([(r.msg.pose.position.x, r.msg.pose.position.y) for r in poses])
    return t, p


def undisturbed(result) -> str:
    """'' if the simulation kept real time, else what disturbed it. Only such sessions can be
    compared: when mbs_sim falls behind, its pacer drops time and the replayed force meets
    another simulation state. (Underruns are not excluded: on this 2-core machine most sessions
    have one to three, and the runs still agree within the bound.)"""
    if "behind real time 0 times" not in result.sim.log():
        return "mbs_sim fell behind real time"
    # the replayer or the bridge's node stalled beyond the user-wrench delay: the push reached
    # the robot late and bunched (a fresh-clone run: replayer 337 ms late, a 27.7 mm swing
    # instead of 33 mm, 5.97 mm apart)
    log = result.bridge.log()
    late = re.search(r"user wrenches: (\d+) received, (\d+) after they were due .*worst "
                     r"([0-9.]+) ms late", log)
    assert late is not None, f"the bridge did not report its user wrenches' arrivals:\n{log}"
    if (int(late[1]) < len(recorded_times_s()) - REPLAY_MISSED_MAX
            or float(late[3]) > REPLAY_LATE_WORST_MS):
        timing = re.search(r"timing error .*ms", result.replay.log())
        return (f"{late[0]} (effort_replay's own "
                f"{timing[0] if timing else 'timing not logged'})")
    # the replay waits until the bridge and this observer matched it (run_session); an observer
    # that still missed the start says the discovery was late anyway, and then the bridge may
    # have missed the start of the push too (a CI run: observer 650 ms late, 11 mm apart)
    seen = len(result.observer.get("/franka/user_wrench"))
    if seen < len(recorded_times_s()) - REPLAY_MISSED_MAX:
        return f"the observer saw {seen} of {len(recorded_times_s())} replayed wrenches"
    return ""


def session_figures(result) -> str:
    """What the bridge reported at the end: underruns and skips distort the path."""
    status = result.observer.get("/franka/status")
    last = status[-1].msg if status else None
    arrivals = re.search(r"user wrenches: .*late\)", result.bridge.log())
    return (f"{len(result.observer.get('/franka/user_wrench'))} replayed wrenches seen, "
            + (f"{last.underruns} underruns, {last.skipped_samples} skipped samples, "
               f"{last.limit_clamps} clamps" if last else "no status")
            + f"; bridge: {arrivals[0] if arrivals else 'no user wrench arrivals logged'}")


@pytest.fixture(scope="module")
def two_replays(tmp_path_factory):
    runs = []
    for i in range(2):
        for attempt in range(3):
            run_dir = tmp_path_factory.mktemp(f"replay{i}_{attempt}")
            spec = SessionSpec(duration_s=6.0, push_duration_s=0.0, replay_file=PUSH,
                               replay_delay_s=0.5, sim_args=SAME_DEADBAND,
                               bridge_args=REPLAY_BRIDGE_ARGS)
            result = run_session(spec, run_dir)
            assert result.replay is not None and result.replay.popen.returncode == 0, \
                result.replay.log()
            t, p = ee_after_replay_start(result)
            disturbed = undisturbed(result)
            print(f"replay {i} attempt {attempt}: {session_figures(result)}")
            if not disturbed:
                break
            print(f"replay {i} attempt {attempt}: {disturbed}; running it again")
        assert not disturbed, f"replay {i}: every attempt was disturbed ({disturbed})"
        runs.append((t, p))
    return runs


def test_the_same_push_replayed_twice_moves_the_robot_the_same_way(two_replays):
    """Compared from the motion's onset: the shape of the response, not the start latency
    (which depends on when each process was scheduled on this loaded 2-core machine)."""
    (t1, p1), (t2, p2) = two_replays
    diff = replay_difference(t1, p1, t2, p2, COMPARED_AFTER_ONSET_S, ALIGN_S)
    assert diff.swing_m > 0.015, diff  # the replayed push swung the pendulum (x, metres)
    print(f"replay onsets {diff.onsets_s[0] * 1e3:.0f} / {diff.onsets_s[1] * 1e3:.0f} ms after "
          f"the first replayed wrench; largest EE difference from the onset: "
          f"{diff.largest_m * 1e3:.2f} mm (x {diff.per_axis_m[0] * 1e3:.2f}, y "
          f"{diff.per_axis_m[1] * 1e3:.2f}; swing {diff.swing_m * 1e3:.1f} mm)")
    # measured with the haptic defaults (2026-12-14, same deadband, 50 ms user-wrench delay,
    # 20 ms buffer; benchmark replay_repeat.json): 0.15-0.45 mm between 6 idle runs; this
    # test's more lenient bridge (REPLAY_BRIDGE_ARGS): 0.59 mm idle, 2.6-3.2 mm starved to 1.4
    # cores
    assert diff.largest_m < 5e-3


def test_replay_straight_into_mbs_sim_swings_the_pendulum_the_robot_follows(tmp_path):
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
                            "-p", "start_after_topic:=/franka/ee_pose", "-p", "delay_s:=1.0",
                            # mbs_sim and this observer: matched late, mbs_sim calibrated on
                            # the push itself once (fresh-clone run, 2026-12-13)
                            "-p", "wait_for_subscribers:=2", params_file=None)
        procs.append(replay)
        assert replay.popen.wait(90) == 0, replay.log()
        time.sleep(2.0)  # the swing after the push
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
    # messages once, give or take what this observer missed
    assert 0.9 * len(recorded) <= len(got) <= len(recorded), (len(got), len(recorded))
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
    ee = np.array([r.msg.pose.position.x for r in observer.get("/franka/ee_pose")])
    assert ee.max() - ee[0] > 0.8 * swing.max(), (ee.max() - ee[0], swing.max())
