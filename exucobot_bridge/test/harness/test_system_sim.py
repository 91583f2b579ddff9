"""Precision claims of the whole loop, asserted in simulated time (harness/system_sim.py).

Every run is deterministic: the real SimSession + Exudyn model + effort filter, the real
ControlLoop + MockPanda, seeded links. Bounds come from the model and the configuration:

* delay: a sample is played out `target_fill` sample periods after it was sent (the buffer
  holds target − ½ samples on average, and a sample closes the half period before it), plus the
  link's mean delay; the measured EE adds the mock's velocity lag τ (first order, unit DC gain:
  a lag of τ for smooth motion).
* RMS after removing the delay: a first-order lag on a swing of amplitude A and angular
  frequency ω leaves A·(1 − 1/√(1 + ω²τ²)) ≈ A·ω²τ²/2 of amplitude error.
* log decrement: 2πζ/√(1 − ζ²) of the model's damping ratio per axis.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from exucobot_bridge.analysis.swing import log_decrement
from exucobot_bridge.analysis.tracking import crossing_delays_s, rms_after_delay_m
from exucobot_bridge.bundled_models.pendulum import theory
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.harness.scenario import Links, Scenario
from exucobot_bridge.harness.system_sim import SystemRun, run, runs_identical
from exucobot_bridge.harness.transport import THESIS_NETWORK, LinkConfig, StallWindow
from exucobot_bridge.loop.loop_config import (
    LoopConfig,
    ScriptedPush,
    envelope_profile,
    robot_limits,
)
from exucobot_bridge.loop.loop_layout import STATE_NAMES
from exucobot_bridge.robot.mock_panda import MockPandaConfig
from exucobot_bridge.simulation.sim_session import SimSessionConfig
from exucobot_bridge.trajectory.limit_guard import backward_euler_peaks, within_limits
from exucobot_bridge.trajectory.streamer_config import StreamerConfig, StreamerState

PUSH = Path(__file__).parents[2] / "data" / "user_push.mcap"
TAU_S = MockPandaConfig().velocity_lag_s
PENDULUM = theory()


def delays_ms(r: SystemRun, series: str) -> np.ndarray:
    """Crossing delays of `series` (reference or measured, x) behind the sent UIP, ms."""
    x0 = r.sample_position_base_m[0, 0]
    sent = r.sample_position_base_m[:, 0] - x0
    levels = np.linspace(-0.5, 0.5, 11) * np.abs(sent).max()
    return 1e3 * crossing_delays_s(r.sample_sent_s, sent, r.t_s, getattr(r, series)[:, 0] - x0,
                                   levels)


def assert_inside_the_envelope(r: SystemRun, config: LoopConfig) -> None:
    """No robot error (the mock judged every joint as the robot does, which is where the
    limits of each configuration bind); velocity and jerk within the envelope -- the robot's
    Cartesian limits unless capped -- on every tick, as the robot differentiates the commands;
    acceleration within it except while a stop brakes within the joint limits of its
    configuration (RAMPING_DOWN, and the few ticks after a resume the guard needs to narrow
    back at the jerk limit), and there within the robot's own Cartesian limit."""
    assert r.fault == "", r.fault
    envelope = envelope_profile(config)
    peaks = backward_euler_peaks(r.twist_base, 1e-3)
    assert peaks["translation_velocity"] <= envelope.translation_velocity_m_s, peaks
    assert peaks["translation_jerk"] <= envelope.translation_jerk_m_s3, peaks
    assert within_limits(peaks, robot_limits(config)), peaks
    v = np.vstack([np.zeros((1, 6)), r.twist_base])
    acceleration = np.linalg.norm(np.diff(v[:, 0:3], axis=0), axis=1) / 1e-3
    ramping = r.streamer_state == STATE_NAMES.index(StreamerState.RAMPING_DOWN.name)
    narrowing_ticks = int(np.ceil(robot_limits(config).translation_acceleration_m_s2
                                  / (0.95 * envelope.translation_jerk_m_s3) * 1e3))
    near_a_stop = np.convolve(ramping, np.ones(narrowing_ticks + 1), "full")[:len(ramping)] > 0
    outside = acceleration[~near_a_stop]
    assert outside.size == 0 or outside.max() <= envelope.translation_acceleration_m_s2, \
        float(outside.max())


@pytest.fixture(scope="module")
def pushed() -> SystemRun:
    return run(Scenario(duration_s=8.0))


@pytest.mark.parametrize(("rate_hz", "link", "mean_delay_ms"), [
    (200.0, LinkConfig(), 0.0),
    (30.0, THESIS_NETWORK, 10.0),  # the thesis's setting: 30 Hz samples, fill 3, its network
])
def test_delay_is_the_target_fill_of_sample_periods_plus_the_network_and_the_robot_lag(
        rate_hz, link, mean_delay_ms, pushed) -> None:
    r = pushed if rate_hz == 200.0 else run(Scenario(
        duration_s=4.5, session=SimSessionConfig(sample_rate_hz=rate_hz),
        links=Links(reference=link)))
    fill = StreamerConfig().target_fill
    analytic_ms = fill * 1e3 / rate_hz + mean_delay_ms
    reference_ms = float(np.median(delays_ms(r, "reference_base_m")))
    measured_ms = float(np.median(delays_ms(r, "measured_base_m")))
    print(f"{rate_hz} Hz: reference {reference_ms:.2f} ms, EE {measured_ms:.2f} ms behind "
          f"(analytic {analytic_ms:.1f} + τ {TAU_S * 1e3:.0f} ms)")
    assert reference_ms == pytest.approx(analytic_ms, abs=2.0)
    assert measured_ms - reference_ms == pytest.approx(TAU_S * 1e3, abs=1.5)
    assert r.counters["underruns"] == 0 and r.fault == ""


def test_the_end_effector_follows_the_uip_within_the_robot_lags_residual(pushed) -> None:
    r = pushed
    sent = r.sample_position_base_m[:, 0]
    delay_s = float(np.median(delays_ms(r, "measured_base_m"))) * 1e-3
    rms = rms_after_delay_m(r.sample_sent_s, sent, r.t_s[r.t_s > 1.2],
                            r.measured_base_m[r.t_s > 1.2, 0], delay_s)
    amplitude = np.abs(sent - sent[0]).max()
    omega = 2 * math.pi / PENDULUM.damped_period_s
    bound = amplitude * (omega * TAU_S) ** 2 / 2
    print(f"RMS {rms * 1e3:.3f} mm after {delay_s * 1e3:.1f} ms; bound {bound * 1e3:.3f} mm")
    assert amplitude > 0.02, "nothing to track"
    assert rms < bound


def test_the_pendulum_swings_along_the_push_and_decays_as_its_damping_predicts(pushed) -> None:
    r = pushed
    d = r.sample_position_base_m - r.sample_position_base_m[0]
    assert 0.02 < d[:, 0].max() < 0.10 and np.abs(d[:, 1]).max() < 1e-4
    measured = r.measured_base_m - r.measured_base_m[0]
    decrement = log_decrement(r.t_s, measured[:, 0], 2.5)
    assert decrement == pytest.approx(PENDULUM.log_decrement, rel=0.05)


def test_calibration_keeps_the_untouched_pendulum_at_rest(pushed) -> None:
    r = pushed
    before_push = r.sample_sent_s < r.model_start_s + 0.99
    d = r.sample_position_base_m[before_push] - r.sample_position_base_m[0]
    assert np.abs(d).max() < 1e-6  # the deadband holds the sensor noise and offsets off


def test_a_three_axis_model_decays_at_its_predicted_log_decrement_on_every_axis() -> None:
    params = {"mass_kg": 6.0, "stiffness_x_n_m": 60.0, "stiffness_y_n_m": 90.0,
              "stiffness_z_n_m": 120.0, "damping_x_ns_m": 3.8, "damping_y_ns_m": 4.6,
              "damping_z_ns_m": 5.4}
    r = run(Scenario(duration_s=5.0, model="mass_spring_damper", model_params=params,
                     push=ScriptedPush((3.0, 3.0, 3.0), 0.5, 0.3)))
    assert_inside_the_envelope(r, Scenario().loop)
    assert r.counters["clamps"] == 0 and r.counters["rejected"] == 0
    measured = r.measured_base_m - r.measured_base_m[0]
    for axis, name in enumerate("xyz"):
        k, c = params[f"stiffness_{name}_n_m"], params[f"damping_{name}_ns_m"]
        zeta = c / (2 * math.sqrt(k * params["mass_kg"]))
        predicted = 2 * math.pi * zeta / math.sqrt(1 - zeta ** 2)
        assert log_decrement(r.t_s, measured[:, axis], 1.7) == pytest.approx(predicted,
                                                                             rel=0.05), name


STIFF_SPRING = {"mass_kg": 1.0, "stiffness_x_n_m": 200.0, "stiffness_y_n_m": 200.0,
                "stiffness_z_n_m": 200.0, "damping_x_ns_m": 2.0, "damping_y_ns_m": 2.0,
                "damping_z_ns_m": 2.0}
"""A model livelier than the fixed envelope (issue 13): 2.25 Hz, a 4 N push asks about
4 m/s²."""


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_model_livelier_than_the_envelope_is_followed_within_the_joint_limits(axis) -> None:
    """Around the ready pose the joint limits (times the 0.9 margin) allow about 2.2 m/s²
    along x, 5.3 along y, 3.8 along z: along y the swing is rendered as the model asks (no
    clamp at all; within the fixed 1.5 m/s² box it was clamped and left the reference by
    ~20 mm). Along z the guard clamps at the peaks and the pursuit (over_limit_policy
    'pursue') keeps the robot within the mock's own lag of the reference all the same. Along
    x the command leaves the model's path where the joints cannot follow, by 21.2 mm at most
    (the farthest episode, measured from the samples' path; from the path plus the blend back
    onto it, as it was measured before, 6.0 mm), and rejoins it."""
    force = [0.0, 0.0, 0.0]
    force[axis] = 4.0
    loop = Scenario().loop
    r = run(Scenario(duration_s=6.0, model="mass_spring_damper", model_params=STIFF_SPRING,
                     push=ScriptedPush((force[0], force[1], force[2]), 0.5, 0.3)))
    assert_inside_the_envelope(r, loop)  # and no robot error
    assert r.counters["rejected"] == 0  # admitted against the robot's limits, none dropped
    lag_s = MockPandaConfig().velocity_lag_s
    stats = r.streamer_stats
    assert stats is not None
    if axis == 1:
        assert r.counters["clamps"] == 0  # the joints allow what the model asks
    else:
        assert r.counters["clamps"] > 0  # it does ask for more than the joints allow
        assert stats.finished_tracking_episodes == stats.tracking_episodes >= 1, stats
    if axis != 0:
        # the robot follows all along, off by the mock's velocity lag times the speed
        speed_all = np.linalg.norm(np.diff(r.reference_base_m, axis=0), axis=1) / 1e-3
        off_all = np.linalg.norm(r.reference_base_m - r.measured_base_m, axis=1)
        assert off_all.max() <= lag_s * speed_all.max() + 1e-4, (off_all.max(), speed_all.max())
    else:
        assert stats.farthest_off_reference_m < 0.0215, stats
    # back on the reference: in the last second the robot is off by no more than the mock's
    # velocity lag times the speed (and a tenth of a millimetre)
    last = r.t_s > r.t_s[-1] - 1.0
    speed = np.linalg.norm(np.diff(r.reference_base_m[last], axis=0), axis=1) / 1e-3
    offset = np.linalg.norm(r.reference_base_m[last] - r.measured_base_m[last], axis=1)
    assert offset.max() <= lag_s * speed.max() + 1e-4, (offset.max(), speed.max())


LIGHT_PENDULUM = {"tip_mass_kg": 1.0, "damping_nms_rad": 0.2}
"""A pendulum a push swings beyond what the robot can follow: 10 N for 0.3 s swing its tip
about ±0.4 m, partly out of the arm's reach."""


@pytest.mark.parametrize(("model", "params", "force_n", "axis"), [
    ("pendulum", LIGHT_PENDULUM, 10.0, 0), ("pendulum", LIGHT_PENDULUM, 10.0, 1),
    ("pendulum", LIGHT_PENDULUM, 20.0, 1)],
    ids=["light-pendulum-10N-x", "light-pendulum-10N-y", "light-pendulum-20N-y"])
def test_a_model_the_robot_cannot_follow_is_followed_within_its_limits_never_a_robot_error(
        model: str, params: dict[str, float], force_n: float, axis: int) -> None:
    """Issue 13's matrix of livelier models (all of it: benchmarks/bench_livelier_models.py;
    the 10-link chain is left to it, its model costs seconds per run): the references leave
    the arm's reach or ask more than its joints allow, and the loop follows as far as they do,
    with no robot error (the mock judges every joint as the robot does), every command within
    the Cartesian envelope. The light pendulum at 20 N along y ended in joint 2's acceleration
    error (1.02×) before the joint map measured the robot's own null-space motion (the guard
    had understated joint accelerations by about 10 % far from home), then folded the arm onto
    joint 4's lower end, where no command kept every joint, until the pursuit of a reference
    out of reach went no faster than the joints allow in any direction."""
    force = [0.0, 0.0, 0.0]
    force[axis] = force_n
    r = run(Scenario(duration_s=4.0, model=model, model_params=params,
                     push=ScriptedPush((force[0], force[1], force[2]), 0.5, 0.3)))
    assert_inside_the_envelope(r, Scenario().loop)
    assert r.counters["clamps"] > 0  # the limits did bind
    assert r.counters["dropped"] == 0
    # livelier than the robot's limits is followed, not refused (admission_factor 10); the
    # 20 N swing leaves the workspace
    refused = r.streamer_stats.rejected_by_reason if r.streamer_stats is not None else {}
    assert set(refused) <= {"OUTSIDE_WORKSPACE"}, refused


def test_the_same_scenario_is_bit_identical_and_another_seed_is_not() -> None:
    lossy = replace(THESIS_NETWORK, loss_probability=0.05)
    scenario = Scenario(duration_s=2.0, seed=7, push=ScriptedPush((5.0, 0.0, 0.0), 0.3, 0.3),
                        links=Links(reference=lossy, wrench=lossy))
    first, second = run(scenario), run(scenario)
    assert first.links["reference"].lost > 0
    assert runs_identical(first, second)
    assert not runs_identical(first, run(replace(scenario, seed=8)))


_replays: dict[float, SystemRun] = {}


def replayed(delay_s: float, again: bool = False) -> SystemRun:
    """The bundled push replayed through a user-wrench link of `delay_s`; cached per delay
    unless `again`."""
    if again or delay_s not in _replays:
        _replays[delay_s] = run(Scenario(
            duration_s=4.2, push=None, user_wrench_file=PUSH, user_wrench_start_s=0.2,
            links=Links(user_wrench=LinkConfig(delay_mean_s=delay_s, in_order=True))))
    return _replays[delay_s]


def test_the_recorded_push_replayed_twice_moves_the_robot_bit_identically() -> None:
    first = replayed(0.0)
    assert first.user_wrench_sent == 695
    d = first.measured_base_m - first.measured_base_m[0]
    assert d[:, 0].max() > 0.02 and d[:, 1].max() > 0.005  # the 5 N / 2 N push, x and y
    assert runs_identical(first, replayed(0.0, again=True))


def test_user_wrenches_are_felt_at_their_due_time_whatever_their_transport_delay() -> None:
    on_time = replayed(0.0)
    assert runs_identical(on_time, replayed(0.045))  # under user_wrench_delay_s (50 ms)
    assert on_time.user_wrench_late == replayed(0.045).user_wrench_late == 0
    assert not runs_identical(on_time, replayed(0.055))  # past it: felt on arrival, late
    assert replayed(0.055).user_wrench_late == 695


def test_the_thesis_jitter_never_makes_a_command_leave_the_envelope() -> None:
    loop = LoopConfig(realtime=False, streamer=StreamerConfig(target_fill=4))
    r = run(Scenario(duration_s=4.0, loop=loop,
                     links=Links(reference=THESIS_NETWORK, wrench=THESIS_NETWORK)))
    assert_inside_the_envelope(r, loop)
    assert r.counters["rejected"] == 0


def test_after_a_100_ms_stall_of_the_simulation_the_delay_returns_to_nominal() -> None:
    r = run(Scenario(duration_s=4.5, sim_stalls=(StallWindow(3.0, 0.1),)))
    assert_inside_the_envelope(r, Scenario().loop)
    nominal_ms = StreamerConfig().target_fill * 5.0
    after = r.t_s > 3.6  # 0.5 s after the stall ended
    x = r.sample_position_base_m[:, 0]
    candidates_ms = np.arange(5.0, 60.0, 1.0)
    rms = [rms_after_delay_m(r.sample_sent_s, x, r.t_s[after], r.reference_base_m[after, 0],
                             d * 1e-3) for d in candidates_ms]
    best_ms = float(candidates_ms[int(np.argmin(rms))])
    print(f"after the stall: best delay {best_ms:.0f} ms, RMS {min(rms) * 1e3:.3f} mm; "
          f"{r.counters['skipped']} samples skipped")
    assert abs(best_ms - nominal_ms) <= 1.0
    assert min(rms) < 0.2e-3 and r.counters["skipped"] > 0  # caught up by skipping, not lagging


def test_a_stalled_simulation_brings_the_robot_to_rest_within_limits() -> None:
    """The stop ramp spends its whole acceleration along the direction of motion: the joint
    limits' budget at the configuration where it began (it decelerated at the isotropic
    split's 1/√3 of a fixed envelope before: 261 ms from 0.11 m/s)."""
    config = Scenario().loop
    stall_s = 2.25  # mid-swing of the first swing
    r = run(Scenario(duration_s=3.0, sim_stalls=(StallWindow(stall_s, 10.0),)))
    assert_inside_the_envelope(r, config)
    speed = np.linalg.norm(r.twist_base[:, :3], axis=1)
    at_stall = speed[r.t_s >= stall_s][0]
    moving = np.flatnonzero(speed > 1e-6)
    rest_s = r.t_s[moving[-1]] - stall_s
    assert r.streamer_stats is not None
    a = r.streamer_stats.last_stop_planned_m_s2
    j = r.streamer_stats.last_stop_planned_jerk_m_s3
    # the buffer plays out, the streamer holds, then a jerk-limited ramp from the speed at stall
    bound_s = (StreamerConfig().target_fill * 5e-3 + config.streamer.hold_timeout_s
               + at_stall / a + a / j + 0.01)
    print(f"{at_stall:.3f} m/s at the stall: at rest after {rest_s * 1e3:.0f} ms "
          f"(bound {bound_s * 1e3:.0f} ms, braking at {a:.2f} m/s²)")
    assert at_stall > 0.03 and a > 1.5  # more than the fixed envelope's 1.5 m/s²
    assert rest_s < bound_s


@pytest.mark.parametrize("skew", [-0.005, 0.005])
def test_a_half_percent_clock_skew_settles_the_buffer_without_drift_or_underrun(skew) -> None:
    """Unregulated, 0.5 % of 200 Hz is one sample a second gained or lost. The playout rate is
    regulated proportionally and integrally (trajectory/clock_skew.py): once the start has
    settled (4 s), the integral learns the skew in about 10 s -- at +0.5 % with a few
    lag-recovery skips on the way, none after -- and then the fill sits on its set point, a
    mean of target − 1 buffered; no underrun, nothing dropped. With the proportional part
    alone the fill settled skew·rate/gain = 2 samples off: at +0.5 % above lag recovery's
    threshold, skipping about a sample a second (15 in this run, a mean fill of 2.55)."""
    r = run(Scenario(duration_s=20.0, clock_skew=skew, push=None))
    streamer = StreamerConfig()
    settled = r.fill[r.t_s > r.model_start_s + 15.0]
    print(f"skew {skew}: fill {settled.min()}..{settled.max()}, mean {settled.mean():.3f} "
          f"(set point {streamer.target_fill - 1}); {r.counters['skipped']} skipped")
    assert r.counters["underruns"] == 0 and r.counters["dropped"] == 0
    assert abs(settled.mean() - (streamer.target_fill - 1)) < 0.15, settled.mean()
    assert r.counters["skipped"] <= 7  # while the integral learns (all before 13 s)


def test_a_push_delivered_in_one_burst_to_a_starved_simulation_swings_it_as_much() -> None:
    """mbs_sim and its wrench subscription starved together for 330 ms (a loaded machine): the
    whole push arrives in one burst, and the catch-up step integrates the stalled interval with
    the burst's mean, so the impulse is kept; the swing differs from the undisturbed one only
    by the impulse's spread (0.33 s instead of 0.3 s at ω = 4.4 rad/s: cos(ωΔt/2) ≈ 1 − 0.1 %,
    plus one step of timing: within 5 %). Applying only the latest sample of the burst — the
    release — would lose the push entirely (it did, in real processes at 0.8 cores)."""
    push = ScriptedPush((5.0, 0.0, 0.0), 0.5, 0.3)
    undisturbed = run(Scenario(duration_s=2.5, push=push))
    # the push starts 0.5 s after the first reference sample reached the bridge (~1.515 s)
    stall = (StallWindow(undisturbed.model_start_s + 0.5, 0.33),)
    starved = run(Scenario(duration_s=2.5, push=push, sim_stalls=stall,
                           links=Links(wrench=LinkConfig(stalls=stall))))

    def peak_m(r: SystemRun) -> float:
        x = r.sample_position_base_m[:, 0]
        return float((x - x[0]).max())

    assert peak_m(undisturbed) > 0.02
    assert peak_m(starved) == pytest.approx(peak_m(undisturbed), rel=0.05)


def test_a_push_beyond_the_reflex_threshold_is_reported_by_name() -> None:
    r = run(Scenario(duration_s=2.0, push=ScriptedPush((60.0, 0.0, 0.0), 0.5, 0.3)))
    assert r.fault.startswith("cartesian_reflex"), r.fault


@pytest.mark.parametrize(("build", "message"), [
    (lambda: Scenario(model="no_such_model"), "scenario model='no_such_model'"),
    (lambda: Scenario(seed=1.5), "scenario seed=1.5 must be an integer"),
    (lambda: LinkConfig(delay_mean_s=-0.01), "delay_mean_s=-0.01 must be a finite delay"),
    (lambda: LinkConfig(loss_probability=1.5), r"loss_probability=1.5 must be a probability"),
    (lambda: Scenario.from_mapping({"links": {"reference": {"loss_probability": -0.1}}}),
     r"links.reference: link loss_probability=-0.1"),
    (lambda: Scenario.from_mapping({"sede": 1}), "unknown scenario field.*sede"),
    (lambda: Scenario.from_mapping({"links": {"refrence": "thesis"}}),
     "unknown scenario link.*refrence"),
])
def test_a_bad_scenario_refuses_to_start_naming_the_parameter(build, message) -> None:
    with pytest.raises(ConfigError, match=message):
        build()
