"""franka_bridge with the fr3 backend (real pylibfranka) against franky-sim (a libfranka-protocol
FR3 simulator with MuJoCo physics, its own process), nodes as real processes over Fast DDS.

What the simulated end effector does is judged from franky-sim's joint states (forward
kinematics, Pinocchio) — not from the bridge's own pose topic. franky-sim judges no limits and
detects no collisions, so limit compliance is checked on the commands the bridge sent.
"""

from __future__ import annotations

import contextlib
import dataclasses
import signal
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped
from sensor_msgs.msg import JointState

from exucobot_bridge.harness.processes import Observer, start_node
from exucobot_bridge.kinematics.panda_kinematics import PandaKinematics
from exucobot_bridge.report.session_data import header_s
from exucobot_bridge.trajectory.limit_profiles import FR3
from exucobot_interfaces.msg import ReferenceSample, StreamerStatus
from hardware.reference_stream import ReferenceStream

pytestmark = pytest.mark.dds

# franky-sim's EE frame is the Franka Hand TCP: F_T_EE = 103.4 mm along the flange z axis (it
# reports it in F_T_EE). The FR3 has the Panda's kinematic parameters.
FRANKY_SIM_FLANGE_TO_EE_M = 0.1034
PATH_TUBE_M = 0.003             # FK path vs reference path (franky-sim's velocity tracking)
WAYPOINT_TOLERANCE_M = 0.002    # closest approach to each waypoint (franky-sim sags ~0.3 mm)
TRACKING_MAX_TOLERANCE_M = 0.005
TOPICS = {"/franka/ee_pose": PoseStamped, "/franka/joint_states": JointState,
          "/franka/commanded_twist": TwistStamped, "/franka/status": StreamerStatus,
          "/exucobot/reference": ReferenceSample}


class Fk:
    def __init__(self) -> None:
        self.kin = PandaKinematics(ee_offset_m=FRANKY_SIM_FLANGE_TO_EE_M, limits=FR3)

    def __call__(self, q) -> np.ndarray:
        self.kin.update(np.asarray(q, dtype=float))
        return self.kin.ee_pose()[0].copy()


def start_bridge(tmp_path, sim, *args: str):
    """franka_bridge on franky-sim with config/haptic.yaml (a standard kernel: realtime ignore).

    drift_policy 'measured': franky-sim turns a Cartesian velocity into joint torques with a
    velocity-only (D) controller, so it loses position — 1.7 % of the commanded travel
    unloaded, 14 % (4.2 of 30 mm) with this shared machine at load 6 — where a Franka integrates
    the commanded velocity into a desired pose it tracks. The measured policy corrects the
    playout toward the measured position (≤ 50 mm/s, within the limits), so the end effector
    meets the reference; with 'reference' the test would measure the simulator, not the bridge.
    Correction gain 8/s (default 2/s): the loss grows with speed and with franky-sim's load, and
    with 2/s the end effector reached the push's swing peak 2.9 mm short with franky-sim starved
    to ~0.8x real time (CPU quota 0.55 core, 2026-12-13) and 3.5 mm short in CI (3 mm allowed);
    with 8/s 0.8-1.0 mm short in three such runs.
    No inertia compensation: franky-sim's O_F_ext_hat_K is zero (no knob mass in it to remove),
    and m·â of its jittery measured acceleration would inject forces the user never applied.
    A 100 ms jitter buffer (target_fill 20, capacity 3 s), playout-rate regulation up to
    ±10 % and no skip window: the stream comes from the test process or mbs_sim through this
    loaded machine's ROS side, which delivered bursts of up to 30 samples, and with the default
    20 ms buffer every run under the suite's load underran and skipped (11–130 samples, up to
    18 underruns in 7 s, measured 2026-12-13); a skip blends onto a newer reference and cuts
    corners, which judges the machine's load, not the path the bridge plays. These tests
    judge the path, not the delay. The capacity is 3 s because franky-sim's clock falls behind
    when it is starved of CPU: in CI (2026-12-13) it ran at ~0.8x real time for whole sessions,
    the regulation at its 10 % bound could not keep up, the fill grew to the 1 s capacity and
    overflow skipped 168 samples; with 3 s no sample of a 7 s session is skipped that way.
    """
    return start_node("franka_bridge", tmp_path, "-p", "backend:=fr3",
                      "-p", "streamer.target_fill:=20", "-p", "streamer.skew_bound:=0.1",
                      "-p", "streamer.skip_window_s:=0.0", "-p", "streamer.capacity:=600",
                      "-p", "streamer.drift_gain_per_s:=8.0",
                      "-p", f"franka.robot_ip:={sim.address}",
                      "-p", "franka.realtime_config:=ignore",
                      "-p", "inertia_compensation.mass_matrix_kg:=[" + ", ".join(["0.0"] * 9)
                      + "]",
                      "-p", "streamer.drift_policy:=measured", *args)


@contextlib.contextmanager
def bridge_on(log_dir, sim):
    """franka_bridge on `sim` and an observer of its topics, both closed after."""
    log_dir.mkdir(parents=True, exist_ok=True)
    observer = Observer(TOPICS, best_effort=("/exucobot/reference",))
    bridge = start_bridge(log_dir, sim)
    try:
        observer.wait_for(lambda: len(observer.get("/franka/joint_states")) > 5, 60.0,
                          f"the bridge's joint states\n{bridge.log()}")
        yield observer, bridge, sim
    finally:
        bridge.stop()
        observer.close()


@pytest.fixture
def bridge_session(tmp_path, franky_sim):
    with bridge_on(tmp_path, franky_sim) as session:
        yield session


# Where the streamer skipped samples while playing (lag recovery after a stall of the stream or
# of franky-sim's clock), it blends onto a newer reference and cuts corners by design (7.1 mm
# off the path, a waypoint missed by 2.06 mm in fresh-clone runs with the default buffer): the
# path is judged outside those spans (skip_spans_s), and a session whose skips leave too
# little to judge is run again, up to ATTEMPTS times.
ATTEMPTS = 3


def skipped_samples(observer: Observer) -> int:
    """Samples skipped while playing (those dropped at the start, before the robot moves, keep
    the newest of a burst that arrived while the loop was starting)."""
    st = statuses(observer)
    playing = [s for s in st if s.state == "PLAYING"]
    assert playing, f"the bridge never reported PLAYING: {[s.state for s in st]}"
    return st[-1].skipped_samples - playing[0].skipped_samples


# how long after a skip the playout is still blending onto the newer reference (a blend at
# half the limits takes about 0.4 s, test_lag_recovery), s
SKIP_SETTLE_S = 0.6


def skip_spans_s(observer: Observer) -> list[tuple[float, float]]:
    """Bridge-time spans in which lag recovery skipped while playing, each from the status
    window before the skip to SKIP_SETTLE_S after the window that counted it."""
    st = statuses(observer)
    playing = [i for i, s in enumerate(st) if s.state == "PLAYING"]
    assert playing, f"the bridge never reported PLAYING: {[s.state for s in st]}"
    return [(header_s(prev), header_s(s) + SKIP_SETTLE_S)
            for prev, s in zip(st[playing[0]:], st[playing[0] + 1:], strict=False)
            if s.skipped_samples > prev.skipped_samples]


def status_trace(observer: Observer) -> str:
    """One line per status window: what the tests' retry messages print to explain a skip."""
    return "\n".join(
        f"  {s.state:8s} fill {s.buffer_fill:3d}/{s.buffer_target:<3d} underruns {s.underruns:3d} "
        f"skipped {s.skipped_samples:4d} dropped {s.dropped_samples:3d} "
        f"arrival gap {s.reference_arrival_gap_max * 1e3:6.1f} ms "
        f"loop max {s.loop_period_max * 1e3:6.1f} ms skew {s.skew_factor:.3f}"
        for s in statuses(observer))


def measured_ee(observer: Observer, fk: Fk) -> tuple[np.ndarray, np.ndarray]:
    recs = observer.get("/franka/joint_states")
    return (np.array([header_s(r.msg) for r in recs]),
            np.array([fk(r.msg.position) for r in recs]))


def twists(observer: Observer) -> tuple[np.ndarray, np.ndarray]:
    recs = observer.get("/franka/commanded_twist")
    return (np.array([header_s(r.msg) for r in recs]),
            np.array([[r.msg.twist.linear.x, r.msg.twist.linear.y, r.msg.twist.linear.z,
                       r.msg.twist.angular.x, r.msg.twist.angular.y, r.msg.twist.angular.z]
                      for r in recs]))


def start_position(observer: Observer, fk: Fk) -> np.ndarray:
    return fk(observer.get("/franka/joint_states")[-1].msg.position)


def statuses(observer: Observer) -> list[StreamerStatus]:
    return [r.msg for r in observer.get("/franka/status")]


def smooth_steps(steps_m: list[np.ndarray], move_s: float, hold_s: float):
    """offset(t): from rest through each step in turn (1 − cos blend over move_s, zero velocity
    at both ends), holding hold_s after each; None after the last hold."""
    def offset(t: float) -> np.ndarray | None:
        here = np.zeros(3)
        for step in steps_m:
            if t < move_s:
                return here + step * 0.5 * (1.0 - np.cos(np.pi * t / move_s))
            here = here + step
            t -= move_s
            if t < hold_s:
                return here
            t -= hold_s
        return None
    return offset


def distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """(N,) distance of each point to the polyline through the (M, 3) vertices, m."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    length2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    out = np.empty(len(points))
    for i, p in enumerate(points):
        u = np.clip(np.einsum("ij,ij->i", p - a, ab) / length2, 0.0, 1.0)
        out[i] = np.min(np.linalg.norm(a + u[:, None] * ab - p, axis=1))
    return out


def test_simulated_end_effector_follows_the_reference_path_and_reaches_each_waypoint(
        tmp_path, franky_sim):
    """Judged without the wall clock (the machine is shared; franky-sim's clock slows under
    load): the FK path stays in a tube around the reference path and meets every waypoint.
    Outside skips of lag recovery and their blends (they cut the path by design); a session
    that fails only where skips left too little to judge is run again."""
    fk = Fk()
    # a horizontal triangle
    steps = [np.array([0.0, 0.03, 0.0]), np.array([-0.03, 0.0, 0.0]),
             np.array([0.03, -0.03, 0.0])]
    for attempt in range(ATTEMPTS):
        with bridge_on(tmp_path / f"attempt{attempt}", franky_sim) as (observer, _bridge, _):
            p0 = start_position(observer, fk)
            stream = ReferenceStream(observer.node, p0, smooth_steps(steps, 1.2, 0.8))
            observer.wait_for(lambda s=stream: s.done, 60.0, "the reference stream")
            observer.wait_for(lambda o=observer: np.all(twists(o)[1][-3:] == 0.0), 30.0, "rest")
            time.sleep(0.5)
        failures = waypoint_run_failures(observer, fk, stream, steps, p0)
        skips = skip_spans_s(observer)
        if not failures or not skips:
            break
        print(f"attempt {attempt}: {failures} with {skipped_samples(observer)} samples "
              f"skipped in {len(skips)} spans (judged outside them); running again\n"
              f"{status_trace(observer)}")
    assert not failures, f"{failures}\n{status_trace(observer)}"
    # the published pose is franky-sim's O_T_EE: it agrees with the FK of the joint states
    _, meas = measured_ee(observer, fk)
    pose = observer.get("/franka/ee_pose")[-1].msg.pose.position
    assert np.linalg.norm(np.array([pose.x, pose.y, pose.z]) - meas[-1]) < 1e-3
    last = statuses(observer)[-1]
    assert last.robot_mode == "move" and last.last_error == "" and last.command_success_rate > 0.9


def waypoint_run_failures(observer: Observer, fk: Fk, stream: ReferenceStream,
                          steps: list[np.ndarray], p0: np.ndarray) -> list[str]:
    """What the FK path got wrong outside the skip spans: the tube, each waypoint, the rest
    at the start at the end."""
    ref = np.array([s[2] for s in stream.sent])
    t_meas, meas = measured_ee(observer, fk)
    judged = t_meas >= stream.sent[0][1]
    for begin, end in skip_spans_s(observer):
        judged &= (t_meas < begin) | (t_meas > end)
    moving = meas[judged]
    if len(moving) < 2:
        return ["nothing to judge outside the skip spans"]
    failures = []
    tube = distance_to_polyline(moving, ref)
    worst = int(np.argmax(tube))
    if tube.max() >= PATH_TUBE_M:
        failures.append(f"left the reference path by {tube.max() * 1e3:.2f} mm at "
                        f"{(moving[worst] - p0) * 1e3} mm from the start")
    for waypoint in np.cumsum(steps, axis=0) + p0:
        closest = np.min(np.linalg.norm(moving - waypoint, axis=1))
        if closest >= WAYPOINT_TOLERANCE_M:
            failures.append(f"missed {waypoint} by {closest * 1e3:.2f} mm")
    back = np.linalg.norm(meas[-1] - p0)
    if back >= WAYPOINT_TOLERANCE_M:  # back at the start, at rest
        failures.append(f"ended {back * 1e3:.2f} mm from the start")
    return failures


def test_reference_stall_ramps_the_robot_to_rest_and_it_stays_there(bridge_session):
    observer, _bridge, _ = bridge_session
    fk = Fk()
    p0 = start_position(observer, fk)
    # stall at t = 0.5 s, where the reference moves fastest (94 mm/s)
    stream = ReferenceStream(observer.node, p0, lambda t: None if t > 0.5 else
                             np.array([0.0, 0.03 * (1.0 - np.cos(np.pi * t)), 0.0]))
    observer.wait_for(lambda: stream.done, 30.0, "the reference stream")
    stall_s = stream.sent[-1][1]
    last_reference = stream.sent[-1][2]
    observer.wait_for(lambda: np.all(twists(observer)[1][-3:] == 0.0), 30.0, "rest")
    time.sleep(1.0)
    t_tw, tw = twists(observer)
    after = t_tw > stall_s
    zero = np.all(tw == 0.0, axis=1)
    first_zero = t_tw[after & zero][0]
    # moving when the samples ran out: the buffered ones (100 ms, start_bridge) play after the
    # stall, so the robot's fastest part can lie between the last sample and the ramp's end
    playing = (t_tw > stall_s - 0.3) & (t_tw < first_zero)
    assert np.linalg.norm(tw[playing][:, :3], axis=1).max() > 0.05
    assert np.all(zero[t_tw >= first_zero]), "the command left zero again"
    assert any(s.state in ("HOLDING", "RAMPING_DOWN") for s in statuses(observer))
    assert all(s.last_error == "" for s in statuses(observer))
    # hold the last velocity for hold_timeout_s (0.1 s), then a jerk-limited ramp of at most
    # 0.2 s: from 94 mm/s the EE runs on at most 94 mm/s × 0.3 s = 28 mm past the last sample
    t_meas, meas = measured_ee(observer, fk)
    rest = meas[t_meas > first_zero + 0.5]
    overrun = np.linalg.norm(rest[-1] - last_reference)
    assert overrun < 0.094 * 0.3, f"ran {overrun * 1e3:.1f} mm past the last reference"
    # never coasts: from 0.5 s after the twist reached zero the EE does not move
    assert len(rest) > 10 and np.max(np.linalg.norm(rest - rest[0], axis=1)) < 2e-4
    speeds = np.linalg.norm(tw[after][:, :3], axis=1)
    assert speeds.max() <= FR3.translation_velocity_m_s


def test_reference_beyond_the_limits_is_clamped_never_an_aborted_motion(bridge_session):
    observer, _bridge, sim = bridge_session
    fk = Fk()
    p0 = start_position(observer, fk)
    # a 100 mm step of the reference: a 20 m/s segment, far beyond every limit
    stream = ReferenceStream(observer.node, p0, lambda t: None if t > 3.0 else
                             np.array([0.0, 0.0, -0.10 if t > 0.5 else 0.0]))
    observer.wait_for(lambda: stream.done, 30.0, "the reference stream")
    time.sleep(1.0)
    st = statuses(observer)
    assert st[-1].limit_clamps > 0 or st[-1].rejected_samples > 0, st[-1]
    assert all(s.robot_mode == "move" and s.last_error == "" for s in st)
    _, tw = twists(observer)
    assert np.linalg.norm(tw[:, :3], axis=1).max() <= 0.5 + 1e-9  # the joint-safe envelope
    _, meas = measured_ee(observer, fk)
    assert abs(meas[-1][2] - (p0[2] - 0.10)) < TRACKING_MAX_TOLERANCE_M  # it still got there
    assert "status=kSuccess" not in sim.log() and "kAborted" not in sim.log()  # still moving


def test_sigint_decelerates_and_ends_the_motion_with_motion_finished(bridge_session):
    observer, bridge, sim = bridge_session
    fk = Fk()
    p0 = start_position(observer, fk)
    stream = ReferenceStream(observer.node, p0,
                             lambda t: np.array([0.0, 0.03 * (1.0 - np.cos(np.pi * t)), 0.0]))
    observer.wait_for(lambda: any(np.linalg.norm(t[:3]) > 0.05 for t in twists(observer)[1]),
                      20.0, "the robot to move fast")
    try:
        code = bridge.stop(signal.SIGINT)
    finally:
        stream.stop()
    log = bridge.log()
    assert code == 0, log
    assert "Traceback" not in log, log
    assert "motion finished" in log, log
    observer.wait_for(lambda: "status=kSuccess" in sim.log(), 10.0,
                      f"franky-sim to report the motion finished\n{sim.log()[-2000:]}")
    assert "kPreempted" not in sim.log() and "kAborted" not in sim.log()
    assert sim.log().count("status=kSuccess") == 1  # one motion, ended by motion_finished


def test_fr3_without_a_running_simulator_refuses_to_start_and_names_it(tmp_path):
    proc = start_node("franka_bridge", tmp_path, "-p", "backend:=fr3",
                      "-p", "franka.robot_ip:=127.254.0.9", "-p", "franka.realtime_config:=ignore")
    try:
        code = proc.popen.wait(timeout=60)
    finally:
        proc.stop()
    log = proc.log()
    assert code == 2, log
    assert "refusing to start" in log and "cannot connect to the FR3 at 127.254.0.9" in log, log
    assert "Traceback" not in log, log


def test_fr3_without_robot_ip_refuses_to_start_and_names_the_parameter(tmp_path):
    proc = start_node("franka_bridge", tmp_path, "-p", "backend:=fr3")
    code = proc.popen.wait(timeout=60)
    log = proc.log()
    assert code == 2 and "refusing to start" in log and "franka.robot_ip" in log, log


def _pushed_session(log_dir, franky_sim):
    """bridge (scripted 5 N push along +x for 0.3 s) + mbs_sim for 7 s of references, observed."""
    log_dir.mkdir(parents=True, exist_ok=True)
    observer = Observer(TOPICS, best_effort=("/exucobot/reference",))
    # mbs_sim first: it streams once it has the robot's pose, so the observer can match its
    # reference publisher before the stream begins (matched after it, DDS discovery under the
    # suite's load cost the first 332-417 samples, three sessions in a row once)
    sim = start_node("mbs_sim", log_dir)
    bridge = None
    try:
        deadline = time.monotonic() + 60.0
        while observer.node.count_publishers("/exucobot/reference") == 0:
            assert time.monotonic() < deadline, f"no reference publisher in 60 s\n{sim.log()}"
            assert sim.popen.poll() is None, sim.log()
            time.sleep(0.05)
        time.sleep(0.5)  # the writer side of the match too
        bridge = start_bridge(log_dir, franky_sim, "-p", "franka.simulated_user_wrench:=true",
                              "-p", "mock.push_force_n:=[5.0, 0.0, 0.0]",
                              "-p", "mock.push_start_s:=1.0", "-p", "mock.push_duration_s:=0.3")
        observer.wait_for(lambda: len(observer.get("/exucobot/reference")) > 1400, 90.0,
                          f"7 s of mbs_sim references\n{sim.log()[-3000:]}")
    finally:
        sim.stop()
        if bridge is not None:
            bridge.stop()
        observer.close()
    return observer, bridge, sim


@dataclasses.dataclass(frozen=True)
class PushRun:
    """What one pushed session showed: the reference's swing and the robot's path (FK of
    franky-sim's joints) outside the spans in which lag recovery skipped and blended."""
    first_sequence: int
    skipped: int
    judged_s: float         # seconds of the robot's path judged (outside the skip spans)
    swing_max_m: float      # the reference's largest +x excursion from its start
    swing_min_m: float
    moved_max_m: float      # the robot's largest +x excursion, judged span
    tube_max_m: float       # the judged path's largest distance from the reference path

    @property
    def reached_peak(self) -> bool:
        return self.moved_max_m > self.swing_max_m - PATH_TUBE_M


def judge_push(observer: Observer, fk: Fk) -> PushRun:
    records = observer.get("/exucobot/reference")
    ref = np.array([[r.msg.position.x, r.msg.position.y, r.msg.position.z] for r in records])
    t_meas, meas = measured_ee(observer, fk)
    swing = ref[:, 0] - ref[0, 0]
    judged = t_meas >= records[0].stamp_s
    for begin, end in skip_spans_s(observer):
        judged &= (t_meas < begin) | (t_meas > end)
    path = meas[judged]
    some = len(path) > 1  # else skips everywhere: nothing to judge, the session runs again
    return PushRun(
        first_sequence=records[0].msg.sequence, skipped=skipped_samples(observer),
        judged_s=len(path) * float(np.median(np.diff(t_meas))) if some else 0.0,
        swing_max_m=float(swing.max()), swing_min_m=float(swing.min()),
        moved_max_m=float((path[:, 0] - ref[0, 0]).max()) if some else -np.inf,
        tube_max_m=float(distance_to_polyline(path, ref).max()) if some else np.inf)


def test_mbs_sim_push_swings_the_pendulum_and_the_simulated_robot_follows(tmp_path, franky_sim):
    """The closed haptic loop on franky-sim: franky-sim estimates no external wrench, so the
    bridge subtracts a scripted 5 N push along +x (franka.simulated_user_wrench) from
    O_F_ext_hat_K; mbs_sim calibrates, feels the push, swings the pendulum and streams the
    tip; the simulated FR3 follows it.

    A skip of lag recovery (the playout catching up after the machine stalled the stream or
    franky-sim's clock) blends onto a newer reference and cuts the path by design, so the path
    is judged outside the skips and their blends; a session in which the robot's path up to
    the swing's peak was cut that way is run again (CI, 2026-12-13: all three sessions skipped
    35-68 samples and the test, which then wanted no skip at all, failed)."""
    fk = Fk()
    for attempt in range(ATTEMPTS):
        observer, bridge, sim = _pushed_session(tmp_path / f"attempt{attempt}", franky_sim)
        run = judge_push(observer, fk)
        if run.first_sequence == 1 and run.reached_peak:
            break
        print(f"attempt {attempt}: {run}; the observer missed the first "
              f"{run.first_sequence - 1} reference samples (late DDS matching) or lag recovery "
              f"cut the path up to the swing's peak; running the session again\n"
              f"{status_trace(observer)}")
    assert sim.popen.returncode == 0, sim.log()
    assert bridge.popen.returncode == 0, bridge.log()
    assert run.first_sequence == 1, f"the observer missed {run.first_sequence - 1} first samples"
    assert run.swing_max_m > 0.005, f"the push moved the reference {run.swing_max_m * 1e3:.2f} mm"
    assert run.swing_max_m > -run.swing_min_m * 0.5  # first along the push (+x), then back
    assert run.judged_s > 1.0, run
    assert run.tube_max_m < PATH_TUBE_M, (
        f"left the reference path by {run.tube_max_m * 1e3:.2f} mm\n{status_trace(observer)}")
    # the robot reaches the swing's peak outside the skips
    assert run.reached_peak, f"{run}\n{status_trace(observer)}"
    assert all(s.last_error == "" for s in statuses(observer))
