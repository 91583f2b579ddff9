"""The closed haptic loop, each node its own process over real Fast DDS, mock Panda as robot.

A scripted 5 N push along +x for 0.3 s reaches the mock Panda's force estimate; franka_bridge
publishes it; mbs_sim filters it, swings the pendulum, streams the tip; the bridge makes the
mock robot follow. Checked here: what no load can change — the swing goes along the push, the
robot moves the same way, no robot error, calibration holds the untouched pendulum, MbsState
matches the reference. Delay, RMS and decay: simulated time (test/harness/test_system_sim.py).
The session is recorded: every message decodes back to its type, the channels carry rosbag2's
metadata, and the report runs on the file.
"""

from __future__ import annotations

import importlib
import itertools
import subprocess

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from support.foxglove import foxglove_counts

from exucobot_bridge.analysis.tracking import tracking
from exucobot_bridge.harness.processes import BIN
from exucobot_bridge.harness.session import SessionSpec, run_session, summarise
from exucobot_bridge.model import InteractiveModel
from exucobot_bridge.nodes.conversions import mbs_state_from_msg
from exucobot_bridge.recording.session_reader import iter_recording, scan_recording
from exucobot_bridge.report.session_data import header_s

PUSH_START_S, PUSH_S, PUSH_N = 1.5, 0.3, 5.0
RUN_S = 4.0

pytestmark = pytest.mark.dds


def series(records, get) -> tuple[np.ndarray, np.ndarray]:
    """(receipt time at this observer, values)."""
    t = np.array([r.stamp_s for r in records])
    return t, np.array([get(r.msg) for r in records])


def source_series(records, get) -> tuple[np.ndarray, np.ndarray]:
    """(header stamp: when the source published it, values)."""
    return np.array([header_s(r.msg) for r in records]), np.array([get(r.msg) for r in records])


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("haptic_loop")


@pytest.fixture(scope="module")
def pushed_loop(run_dir):
    spec = SessionSpec(duration_s=RUN_S, push_force_n=(PUSH_N, 0.0, 0.0),
                       push_start_s=PUSH_START_S, push_duration_s=PUSH_S,
                       record_to=run_dir / "session.mcap")
    result = run_session(spec, run_dir)
    assert result.bridge.popen.returncode == 0, result.bridge.log()
    assert result.sim.popen.returncode == 0, result.sim.log()
    assert result.recorder is not None and result.recorder.popen.returncode == 0, \
        result.recorder.log()
    return result.observer, result.bridge, result.sim


@pytest.fixture(scope="module")
def recorded_session(pushed_loop, run_dir):
    """The pushed session's recording (written by the recorder node of the same session)."""
    return run_dir / "session.mcap"


def test_push_swings_the_pendulum_along_the_push(pushed_loop) -> None:
    observer, _, _ = pushed_loop
    _, ref = series(observer.get("/exucobot/reference"),
                    lambda m: (m.position.x, m.position.y, m.position.z))
    dx = ref[:, 0] - ref[0, 0]
    # impulse 1.5 N·s on ~6 kg at ω0 = 4.43 rad/s: first swing ≈ 5 cm; a starved machine
    # delivers less of the push (16 mm seen with a full session beside this one): the contract
    # is the direction and a coarse size; the amplitude is the harness's
    assert 0.005 < dx.max() < 0.10, f"peak +x swing {dx.max():.4f} m"
    assert np.abs(ref[:, 1] - ref[0, 1]).max() < 0.005, "no swing sideways to the push"


def test_measured_end_effector_moves_along_the_reference(pushed_loop) -> None:
    """The robot moves the right way: its first excursion beyond 5 mm is along +x, as the
    swing's, and dominates y and z by 2x. How closely and how late it follows (RMS, delay) is
    judged in simulated time (test/harness/test_system_sim.py), where no machine load can
    change the verdict; here the figures are only printed (on a loaded machine the robot has
    reached only half the swing's peak: underruns and skips)."""
    observer, _, _ = pushed_loop
    t_ref, ref = source_series(observer.get("/exucobot/reference"), lambda m: m.position.x)
    poses = observer.get("/franka/ee_pose")
    t_ee, ee = source_series(poses, lambda m: m.pose.position.x)
    p = np.array([(r.msg.pose.position.x, r.msg.pose.position.y, r.msg.pose.position.z)
                  for r in poses])
    result = tracking(t_ref, ref, t_ee, ee, max_lag_s=0.3)
    print(f"on this machine now: delay {result.delay_s * 1e3:.0f} ms, RMS "
          f"{result.rms_error_m * 1e3:.2f} mm, EE peak {(ee - ee[0]).max() * 1e3:.1f} mm for "
          f"{(ref - ref[0]).max() * 1e3:.1f} mm (bounds: simulated time)")
    assert (ref - ref[0]).max() > 0.005, "nothing to follow"
    d = p - p[0]
    moved = np.flatnonzero(np.linalg.norm(d, axis=1) > 0.005)
    assert len(moved), f"the EE never moved 5 mm (largest {np.abs(d).max() * 1e3:.2f} mm)"
    first = d[moved[0]]
    assert first[0] > 0.0 and abs(first[0]) > 2.0 * max(abs(first[1]), abs(first[2])), (
        f"first excursion {np.round(first * 1e3, 2)} mm is not along +x")


def test_state_topics_send_each_loop_tick_once_and_in_order(recorded_session) -> None:
    """The bridge's state topics come from timers topped up from the loop's tick history
    (loop/tick_history.py): whatever the timers' lateness, each message is a tick of its own,
    stamped by the loop, none twice, none backwards (as recorded, in arrival order)."""
    types = {"/franka/ee_pose": PoseStamped, "/franka/joint_states": JointState,
             "/franka/external_wrench": WrenchStamped, "/franka/commanded_twist": TwistStamped}
    stamps: dict[str, list[int]] = {topic: [] for topic in types}
    for m in iter_recording(recorded_session):
        if m.topic in types:
            stamp = deserialize_message(m.data, types[m.topic]).header.stamp
            stamps[m.topic].append(stamp.sec * 1_000_000_000 + stamp.nanosec)
    for topic, values in stamps.items():
        assert len(values) > 10, (topic, len(values))
        assert np.all(np.diff(values) > 0), (topic, int(np.diff(values).min()))


def test_loop_runs_without_robot_error(pushed_loop) -> None:
    observer, _, _ = pushed_loop
    status = [r.msg for r in observer.get("/franka/status")]
    assert status, "no StreamerStatus received"
    assert all(s.last_error == "" for s in status), status[-1].last_error
    assert any(s.state == "PLAYING" for s in status), "the streamer never played"


def test_calibration_keeps_the_untouched_pendulum_at_rest(pushed_loop) -> None:
    observer, _, _ = pushed_loop
    records = observer.get("/exucobot/reference")
    # simulation time, from the messages: the push starts 1.5 s after the first sample
    t0 = records[0].msg.sim_time
    before_push = [r.msg for r in records if r.msg.sim_time < t0 + 1.0]
    assert records[0].msg.sequence <= 10, "the observer missed the start of the simulation"
    assert len(before_push) >= 2
    p = np.array([(m.position.x, m.position.y, m.position.z) for m in before_push])
    assert np.abs(p - p[0]).max() < 0.001, "static wrench offsets moved the pendulum"


def test_second_model_runs_through_the_same_loop(tmp_path) -> None:
    """mass_spring_damper (2 kg, 50 N/m along x, ζ = 0.2) through the same nodes: a 2 N push
    deflects it by about F/k, it settles back, the robot follows, nothing is rejected. (The
    model's default 200 N/m swings at 10 rad/s with 3 m/s², beyond the joint-safe envelope of
    1.5 m/s²: the robot would clamp, correctly, and not follow.)"""
    spec = SessionSpec(duration_s=5.0, push_force_n=(2.0, 0.0, 0.0), push_start_s=1.0,
                       push_duration_s=PUSH_S,
                       sim_args=("-p", "model:=mass_spring_damper",
                                 "-p", "model_params:=[stiffness_x_n_m=50.0]"))
    result = run_session(spec, tmp_path)
    assert result.sim.popen.returncode == 0, result.sim.log()
    refs = [r.msg for r in result.observer.get("/exucobot/reference")]
    x = np.array([m.position.x for m in refs]) - refs[0].position.x
    sim_time_s = np.array([m.sim_time for m in refs])
    # along the push, at most F/k (a starved wrench stream delivers less of the push)
    assert 0.002 < x.max() < 0.08, f"peak deflection {x.max():.4f} m (F/k = 0.04 m)"
    # settling, judged in simulation time: 2 s after the peak, e^(-ζω·2 s) = e^(-2) of it
    # (the push comes 1 s after the bridge's first sample, later on a starved machine: the
    # session then has less simulated time after it, and says so)
    peak = int(np.argmax(x))
    after = sim_time_s >= sim_time_s[peak] + 2.0
    assert after.any(), (f"the session ended {sim_time_s[-1] - sim_time_s[peak]:.2f} s of "
                         "simulation time after the peak: nothing to judge the settling on")
    assert abs(x[after][-1]) < 0.5 * x.max(), (
        f"not settling: {x[after][-1]:.4f} m 2 s after a {x.max():.4f} m peak")
    metrics = summarise(result)
    assert metrics["robot_errors"] == 0, metrics


def test_mbs_state_lets_a_mirror_show_the_tip_where_the_reference_puts_it(pushed_loop) -> None:
    """MbsState at ~60 Hz; applied to a second, non-integrating build of the same model (what
    the VR node does) it puts the tip where the ReferenceSample of the same sim time has it."""
    observer, _, _ = pushed_loop
    states = [r.msg for r in observer.get("/exucobot/mbs_state")]
    assert len(states) > 5, "no MbsState stream"
    sim_times = np.array([s.sim_time for s in states])
    assert np.all(np.diff(sim_times) > 0.0), "MbsState out of simulation-time order"
    assert all(b.step > a.step for a, b in itertools.pairwise(states))
    refs = {round(r.msg.sim_time, 6): r.msg for r in observer.get("/exucobot/reference")}
    mirror = InteractiveModel.load("pendulum")
    first = states[0]
    ref0 = refs[round(first.sim_time, 6)]
    mirror.apply_system_state(mbs_state_from_msg(first))
    offset = np.array([ref0.position.x, ref0.position.y, ref0.position.z]) - \
        mirror.uip_state().position_m  # the start-pose mapping (identity rotation)
    checked = 0
    for state in states:  # every one (a stride made the count depend on the load's rate)
        ref = refs.get(round(state.sim_time, 6))
        if ref is None:
            continue
        mirror.apply_system_state(mbs_state_from_msg(state))
        tip_base = mirror.uip_state().position_m + offset
        assert np.allclose(tip_base, [ref.position.x, ref.position.y, ref.position.z],
                           atol=1e-9), state.sim_time
        checked += 1
    assert checked > 5


def test_every_recorded_message_decodes_back_to_its_type(recorded_session):
    path = recorded_session
    scan = scan_recording(path)
    expected = {"/franka/ee_pose", "/franka/joint_states", "/franka/external_wrench",
                "/franka/commanded_twist", "/franka/status", "/exucobot/reference",
                "/exucobot/mbs_state"}
    assert expected <= set(scan.counts), scan.counts
    sequences = []
    for m in iter_recording(path):
        package, kind, name = m.schema_name.split("/")
        msg_type = getattr(importlib.import_module(f"{package}.{kind}"), name)
        decoded = deserialize_message(m.data, msg_type)
        assert isinstance(decoded, msg_type)
        if m.topic == "/exucobot/reference":
            sequences.append(decoded.sequence)
    # the recorder, started before mbs_sim, holds the stream from its first sample: mbs_sim's
    # start waits for its subscription too (wait_for_subscribers, as haptic.launch.py sets it)
    assert sequences and min(sequences) == 1, sequences[:5]


def test_foxglove_decodes_every_message_of_the_recording(recorded_session):
    """The recorder's own file, message for message, with Foxglove's libraries (Node)."""
    decoded = foxglove_counts(recorded_session)[str(recorded_session)]
    assert decoded == scan_recording(recorded_session).counts


def test_channels_carry_the_metadata_rosbag2_writes(recorded_session):
    path = recorded_session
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
    path = recorded_session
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
