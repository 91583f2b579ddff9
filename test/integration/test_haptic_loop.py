"""The closed haptic loop, each node its own process over real Fast DDS, mock Panda as robot.

A scripted 5 N push along +x for 0.3 s reaches the mock Panda's force estimate; franka_bridge
publishes it; mbs_sim filters it, swings the pendulum, streams the tip; the bridge makes the
mock robot follow. Checked: the swing, the tracking, the decay, no errors, calibration.
"""

from __future__ import annotations

import itertools
import threading

import numpy as np
import pytest

from exucobot_bridge.analysis.tracking import tracking
from exucobot_bridge.bundled_models.pendulum import DEFAULTS as PENDULUM_DEFAULTS
from exucobot_bridge.bundled_models.pendulum import theory
from exucobot_bridge.harness.session import SessionSpec, run_session, summarise
from exucobot_bridge.model import InteractiveModel
from exucobot_bridge.nodes.conversions import mbs_state_from_msg
from exucobot_bridge.report.session_data import header_s

PUSH_START_S, PUSH_S, PUSH_N = 1.5, 0.3, 5.0
RUN_S = 9.0

pytestmark = pytest.mark.dds


def series(records, get) -> tuple[np.ndarray, np.ndarray]:
    """(receipt time at this observer, values)."""
    t = np.array([r.stamp_s for r in records])
    return t, np.array([get(r.msg) for r in records])


def source_series(records, get) -> tuple[np.ndarray, np.ndarray]:
    """(header stamp: when the source published it, values)."""
    return np.array([header_s(r.msg) for r in records]), np.array([get(r.msg) for r in records])


@pytest.fixture(scope="module")
def pushed_loop(tmp_path_factory):
    spec = SessionSpec(duration_s=RUN_S, push_force_n=(PUSH_N, 0.0, 0.0),
                       push_start_s=PUSH_START_S, push_duration_s=PUSH_S)
    result = run_session(spec, tmp_path_factory.mktemp("haptic_loop"))
    assert result.bridge.popen.returncode == 0, result.bridge.log()
    assert result.sim.popen.returncode == 0, result.sim.log()
    return result.observer, result.bridge, result.sim


def test_push_swings_the_pendulum_along_the_push(pushed_loop) -> None:
    observer, _, _ = pushed_loop
    _, ref = series(observer.get("/exucobot/reference"),
                    lambda m: (m.position.x, m.position.y, m.position.z))
    dx = ref[:, 0] - ref[0, 0]
    # impulse 1.5 N·s on ~6 kg at ω0 = 4.43 rad/s: first swing ≈ 5 cm
    assert 0.02 < dx.max() < 0.10, f"peak +x swing {dx.max():.4f} m"
    assert np.abs(ref[:, 1] - ref[0, 1]).max() < 0.005, "no swing sideways to the push"


def test_measured_end_effector_follows_the_reference(pushed_loop) -> None:
    """Timed by the sources' stamps (mbs_sim's publish time, the robot tick of the pose; one
    wall clock on this machine), as the report does: this observer's receipt times add its
    own executor's backlog, which differs between the 200 Hz reference and the ~600 Hz pose
    (both best effort, 100 deep). Timed by receipt, a CI run's robot seemed to lag the
    reference by 10 ms (34-40 ms in every run here) and to be 2.07 mm RMS off it. Reproduced
    with two busy Python threads in the observer's process and two busy loops beside it
    (references then reached it 86-228 ms late in the median): by receipt 0-27 ms and
    2.6-5.3 mm RMS, by the sources' stamps 41-55 ms and 0.25-0.67 mm (2026-12-13, 3 runs)."""
    observer, _, _ = pushed_loop
    references = observer.get("/exucobot/reference")
    poses = observer.get("/franka/ee_pose")
    t_ref, ref = source_series(references, lambda m: m.position.x)
    t_ee, ee = source_series(poses, lambda m: m.pose.position.x)
    result = tracking(t_ref, ref, t_ee, ee, max_lag_s=0.3)
    status = observer.get("/franka/status")[-1].msg
    backlog_ms = 1e3 * np.array([r.stamp_s - header_s(r.msg) for r in references])
    figures = (f"delay {result.delay_s * 1e3:.0f} ms; {status.underruns} underruns, "
               f"{status.skipped_samples} skipped samples, {status.limit_clamps} clamps; "
               f"references reached this observer {np.median(backlog_ms):.1f} ms (median), "
               f"{backlog_ms.max():.1f} ms (max) after they were sent; threads in this test "
               f"process: {sorted(t.name for t in threading.enumerate())}")
    print(figures)
    assert result.peak_reference_m > 0.02, "nothing to track"
    assert result.rms_error_m < 0.002, (
        f"RMS tracking error {result.rms_error_m * 1e3:.2f} mm; {figures}")
    assert result.delay_s < 0.15, f"measured motion lags the reference: {figures}"


def test_swing_decays_as_the_damping_predicts(pushed_loop) -> None:
    observer, _, _ = pushed_loop
    t, x = series(observer.get("/exucobot/reference"), lambda m: m.position.x)
    x = x - x[0]
    after = t > t[np.argmax(x)] - 0.01
    t, x = t[after], x[after]
    peaks = [i for i in range(1, len(x) - 1) if x[i] >= x[i - 1] and x[i] > x[i + 1]
             and x[i] > 0.003]
    assert len(peaks) >= 3, f"expected several swings, found {len(peaks)} peaks"
    decrements = np.log(x[peaks[:-1]] / x[peaks[1:]])
    expected = theory(dict(PENDULUM_DEFAULTS)).log_decrement
    assert np.all(np.abs(decrements - expected) < 0.25 * expected), (
        f"log decrements {np.round(decrements, 3)} vs {expected:.3f} predicted")
    periods = np.diff(t[peaks])
    assert np.all(np.abs(periods - theory(dict(PENDULUM_DEFAULTS)).damped_period_s) < 0.1)


def test_loop_runs_without_robot_error_or_steady_state_underrun(pushed_loop) -> None:
    observer, _, _ = pushed_loop
    status = [r.msg for r in observer.get("/franka/status")]
    assert status, "no StreamerStatus received"
    assert all(s.last_error == "" for s in status), status[-1].last_error
    playing = [s for s in status if s.state == "PLAYING"]
    assert playing, "the streamer never played"
    assert playing[-1].rejected_samples == 0, playing[-1].last_reject_reason
    # An underrun is the buffer running dry. The robot's clock keeps running (the mock's too),
    # so on this non-RT 2-core machine a stall of the sample stream longer than the buffer is
    # a real underrun. The buffer holds target − 0.5 samples on average (the playout-rate
    # regulation's set point), about one less just before a sample arrives, and the regulation
    # lets it wander by half a sample: (4 − 2) × 5 ms = 10 ms is its lowest (runs beside busy
    # loops underran on arrival gaps of 17.6 ms and, without niceness, 13.6 ms). Every
    # underrun while playing must be explained by such a measured stall: a gap in the
    # reference stream's arrivals (seen by this observer, or by the bridge's node itself: its
    # executor can stall while the observer's does not) or a loop period beyond 20 ms, in that
    # status window or the next (a late sample's gap is counted when it arrives, after the
    # underrun).
    arrivals = np.array([r.stamp_s for r in observer.get("/exucobot/reference")])
    buffer_s = (playing[-1].buffer_target - 2) * float(np.median(np.diff(arrivals)))
    gaps = arrivals[1:][np.diff(arrivals) > buffer_s]
    stamps = [r.stamp_s for r in observer.get("/franka/status") if r.msg.state == "PLAYING"]
    windows = list(zip(stamps, playing, strict=True))
    for i, ((t_prev, prev), (t, s)) in enumerate(itertools.pairwise(windows)):
        if s.underruns == prev.underruns:
            continue
        after = windows[i + 2][1] if i + 2 < len(windows) else s
        stalled_loop = s.loop_period_max > 0.02
        stalled_stream = np.any((gaps > t_prev - 0.3) & (gaps < t + 0.05))
        stalled_at_bridge = max(s.reference_arrival_gap_max,
                                after.reference_arrival_gap_max) > buffer_s
        assert stalled_loop or stalled_stream or stalled_at_bridge, (
            f"underrun between {t_prev:.3f} and {t:.3f} s without a measured stall (loop "
            f"period max {s.loop_period_max * 1e3:.1f} ms, no reference gap > "
            f"{buffer_s * 1e3:.1f} ms at this observer, largest gap at the bridge "
            f"{max(s.reference_arrival_gap_max, after.reference_arrival_gap_max) * 1e3:.1f} ms)")


def test_calibration_keeps_the_untouched_pendulum_at_rest(pushed_loop) -> None:
    observer, _, _ = pushed_loop
    records = observer.get("/exucobot/reference")
    # simulation time, from the messages: the push starts 1.5 s after the first sample
    t0 = records[0].msg.sim_time
    before_push = [r.msg for r in records if r.msg.sim_time < t0 + 1.0]
    assert records[0].msg.sequence <= 10, "the observer missed the start of the simulation"
    assert len(before_push) > 50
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
    assert 0.01 < x.max() < 0.08, f"peak deflection {x.max():.4f} m (F/k = 0.04 m)"
    assert abs(x[-1]) < 0.004, f"not settled: {x[-1]:.4f} m"
    metrics = summarise(result)
    assert metrics["rms_tracking_error_mm"] < 2.0, metrics
    assert metrics["robot_errors"] == 0 and metrics["rejected_samples"] == 0, metrics


def test_mbs_state_lets_a_mirror_show_the_tip_where_the_reference_puts_it(pushed_loop) -> None:
    """MbsState at ~60 Hz; applied to a second, non-integrating build of the same model (what
    the VR node does) it puts the tip where the ReferenceSample of the same sim time has it."""
    observer, _, _ = pushed_loop
    states = [r.msg for r in observer.get("/exucobot/mbs_state")]
    assert len(states) > 30, "no MbsState stream"
    sim_times = np.array([s.sim_time for s in states])
    rate_hz = 1.0 / np.median(np.diff(sim_times))
    assert 40.0 < rate_hz < 80.0, f"MbsState at {rate_hz:.1f} Hz, configured 60"
    assert all(b.step > a.step for a, b in itertools.pairwise(states))
    refs = {round(r.msg.sim_time, 6): r.msg for r in observer.get("/exucobot/reference")}
    mirror = InteractiveModel.load("pendulum")
    first = states[0]
    ref0 = refs[round(first.sim_time, 6)]
    mirror.apply_system_state(mbs_state_from_msg(first))
    offset = np.array([ref0.position.x, ref0.position.y, ref0.position.z]) - \
        mirror.uip_state().position_m  # the start-pose mapping (identity rotation)
    checked = 0
    for state in states[::10]:
        ref = refs.get(round(state.sim_time, 6))
        if ref is None:
            continue
        mirror.apply_system_state(mbs_state_from_msg(state))
        tip_base = mirror.uip_state().position_m + offset
        assert np.allclose(tip_base, [ref.position.x, ref.position.y, ref.position.z],
                           atol=1e-9), state.sim_time
        checked += 1
    assert checked > 5
