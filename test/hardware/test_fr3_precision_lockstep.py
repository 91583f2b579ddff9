"""Precision claims of the bridge's loop on the FR3, asserted on robot time: the real ControlLoop
with the real fr3 backend (pylibfranka) against franky-sim (MuJoCo) in lockstep — one robot
millisecond per command, whatever the machine's load (harness/fr3_lockstep.py). The bounds
come from the limits and from franky-sim's model, and no verdict depends on the wall clock.

One lockstep simulator serves the module (its start takes seconds); each test connects anew
and judges motion relative to where the robot then stands.

franky-sim judges no limits and detects no collisions, so limit compliance is checked on the
commands the loop sent; what the end effector did is judged from franky-sim's joint positions
(forward kinematics).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from exucobot_bridge.effort import EffortFilterConfig
from exucobot_bridge.harness.fr3_lockstep import fr3_lockstep
from exucobot_bridge.harness.franky_sim_server import FrankySim, next_loopback_address
from exucobot_bridge.harness.scenario import Scenario
from exucobot_bridge.harness.system_sim import run
from exucobot_bridge.loop.loop_config import ScriptedPush, envelope_profile, robot_limits
from exucobot_bridge.robot.backend import CONTROL_PERIOD_NS
from exucobot_bridge.robot.franka_config import FrankaConfig
from exucobot_bridge.trajectory.delay_policy import stop_time_bound_s
from exucobot_bridge.trajectory.streamer_config import StreamerStats
from hardware.lockstep_run import (
    SAMPLE_PERIOD_TICKS,
    LockstepLoop,
    Trace,
    distance_to_polyline,
    loop_config,
    play,
    smooth_steps,
)

CONFIG = loop_config()
ENVELOPE = envelope_profile(CONFIG)  # the FR3's own Cartesian limits: no caps configured
STREAMER = CONFIG.streamer
SAMPLE_PERIOD_S = SAMPLE_PERIOD_TICKS * CONTROL_PERIOD_NS * 1e-9
# franky-sim resolves a Cartesian velocity into joint torques with a velocity-only (D) loop and
# loses about 2 % of the commanded travel; the measured drift policy corrects it at
# drift_gain_per_s (2/s), so within one leg of a path the end effector lags the playout by up
# to ~2 % of the leg. Path and corner bounds below are that loss for a 42 mm leg (0.85 mm)
# plus franky-sim's sag at rest (~0.1 mm).
FRANKY_SIM_TRAVEL_LOSS = 0.02
FRANKY_SIM_SAG_M = 1e-4
# the guard keeps every command within limit_scale of the Cartesian limits (and within the
# joint limits mapped at the commanded joints, which franky-sim reports as its measured ones
# and does not judge: the mock does), with float slack
SCALE = STREAMER.limit_scale * (1.0 + 1e-6)
VELOCITY_BOUND = ENVELOPE.translation_velocity_m_s * SCALE
ACCELERATION_BOUND = ENVELOPE.translation_acceleration_m_s2 * SCALE
JERK_BOUND = ENVELOPE.translation_jerk_m_s3 * SCALE


def _stop_bounds(stats: StreamerStats) -> tuple[float, float, float]:
    """(the stop ramp's per-axis acceleration along y, m/s²; its per-axis jerk, m/s³; the
    bound on the commanded acceleration norm during the stop, m/s²) for the last stop. Along
    y the ramp gives y all but a 1e-3 share of the budget it braked with (the FR3's joint
    limits at its configuration), which must beat the planner's own worst-direction share
    there, and never more than the FR3's Cartesian 9 m/s²."""
    budget_m_s2 = stats.last_stop_acceleration_m_s2
    assert budget_m_s2 == stats.last_stop_planned_m_s2
    assert 0.0 < budget_m_s2 <= robot_limits(CONFIG).translation_acceleration_m_s2, budget_m_s2
    jerk = stats.last_stop_planned_jerk_m_s3 / np.sqrt(3)  # the least any axis gets
    return 0.999 * budget_m_s2, jerk, budget_m_s2 * (1.0 + 1e-6)


@pytest.fixture(scope="module")
def lockstep_sim(tmp_path_factory: pytest.TempPathFactory) -> Iterator[FrankySim]:
    log = Path(tmp_path_factory.mktemp("franky-sim")) / "franky-sim.log"
    with FrankySim(next_loopback_address(), log, lockstep=True) as sim:
        yield sim


def accelerations(trace: Trace) -> tuple[np.ndarray, np.ndarray]:
    """Per-tick commanded translational acceleration and jerk magnitudes (ticks 1.., 2..)."""
    v = np.array(trace.twist_base)[:, :3]
    a = np.diff(v, axis=0) / 1e-3
    return np.linalg.norm(a, axis=1), np.linalg.norm(np.diff(a, axis=0) / 1e-3, axis=1)


def assert_clean_motion(trace: Trace) -> None:
    """Every tick one robot millisecond, the robot moving all along (idle only after the last
    tick's motion_finished), no error."""
    assert trace.counters["missed_ticks"] == 0, trace.counters
    assert trace.counters["errors"] == 0 and trace.last_error == "", trace.last_error
    assert set(trace.mode[:-1]) == {"move"}, sorted(set(trace.mode))
    # (the last tick ends the motion and reads the idle robot: its clock ran on meanwhile)
    assert np.allclose(np.diff(trace.t_s[:-1]), 1e-3), "robot time advanced other than 1 ms"


def test_end_effector_follows_a_triangle_within_franky_sims_travel_loss_and_meets_each_corner(
        lockstep_sim: FrankySim) -> None:
    legs = [np.array([0.0, 0.03, 0.0]), np.array([-0.03, 0.0, 0.0]),
            np.array([0.03, -0.03, 0.0])]
    move_s, hold_s = 0.5, 0.2
    longest = max(float(np.linalg.norm(leg)) for leg in legs)
    tube_bound = FRANKY_SIM_TRAVEL_LOSS * longest + FRANKY_SIM_SAG_M
    with fr3_lockstep(sim=lockstep_sim) as run:
        loop = LockstepLoop(run, CONFIG)
        p0 = loop.start_base_m
        trace = play(loop, smooth_steps(legs, move_s, hold_s), after_s=0.2)
    assert_clean_motion(trace)
    a = trace.arrays()
    t, fk, sent = a["t_s"], a["fk_base_m"], a["sent_base_m"]
    # franky-sim's reported O_T_EE is the FK of its joints (the Hand TCP)
    assert np.max(np.linalg.norm(a["measured_base_m"] - fk, axis=1)) < 1e-6
    tube = distance_to_polyline(fk, sent)
    assert tube.max() < tube_bound, (
        f"left the reference path by {tube.max() * 1e3:.3f} mm (bound {tube_bound * 1e3:.2f})")
    # at the end of each hold the end effector stands on its corner
    for i, corner in enumerate(np.cumsum(legs, axis=0) + p0):
        end_of_hold = np.searchsorted(t, (i + 1) * (move_s + hold_s))
        miss = np.linalg.norm(fk[end_of_hold] - corner)
        assert miss < tube_bound, f"corner {i + 1} missed by {miss * 1e3:.3f} mm"
    peak_speed = np.pi / 2 * longest / move_s  # the 1 − cos blend's peak
    speeds = np.linalg.norm(a["twist_base"][:, :3], axis=1)
    assert peak_speed * 0.9 < speeds.max() < peak_speed * 1.1
    assert trace.counters["clamps"] == 0 and trace.counters["rejected"] == 0
    assert trace.counters["skipped"] == 0


def test_reference_stall_holds_the_last_velocity_then_ramps_to_rest_within_the_limits(
        lockstep_sim: FrankySim) -> None:
    """The stream stops at 0.5 s, where the reference moves fastest (94 mm/s): the loop plays
    the buffered samples, holds the last velocity for exactly hold_timeout_s, then ramps to
    zero as fast as the FR3's joint limits at that configuration allow (the stop budget,
    kinematics/stop_budget.py: along y several times the envelope) -- libfranka judges every
    command; the end effector runs on no further than that and then stands still."""
    with fr3_lockstep(sim=lockstep_sim) as run:
        loop = LockstepLoop(run, CONFIG)
        trace = play(loop, lambda t: None if t > 0.5 else
                     np.array([0.0, 0.03 * (1.0 - np.cos(np.pi * t)), 0.0]), after_s=0.8,
                     finish=False)
        stats = loop.loop.streamer.stats
        loop.finish()
    ramp_acceleration, ramp_jerk, acceleration_bound = _stop_bounds(stats)
    a = trace.arrays()
    t, tw, fk, state = a["t_s"], a["twist_base"], a["fk_base_m"], a["state"]
    last_sample_s = a["sent_s"][-1]  # robot time the last sample arrived
    holding = np.flatnonzero((state == "HOLDING") & (t > last_sample_s))
    ramping = np.flatnonzero((state == "RAMPING_DOWN") & (t > last_sample_s))
    assert len(holding) and len(ramping), sorted(set(state))
    hold_s, ramp_s = t[holding[0]], t[ramping[0]]
    zero = np.all(tw == 0.0, axis=1)
    rest_s = t[(t > ramp_s) & zero][0]
    held = tw[holding[0]:ramping[0]]
    speed = float(np.abs(held[0][:3]).max())
    assert speed > 0.09, f"the stall came at {speed * 1e3:.0f} mm/s, not at full speed"
    # the buffer runs dry (target_fill samples behind, plus the one in flight) ...
    assert hold_s - last_sample_s <= (STREAMER.target_fill + 1) * SAMPLE_PERIOD_S
    # ... the last velocity is held for hold_timeout_s (plus the drift correction) ...
    assert np.abs(held - held[0]).max() <= STREAMER.max_drift_correction_m_s
    assert ramp_s - hold_s == pytest.approx(STREAMER.hold_timeout_s, abs=1.5e-3)
    # ... then a time-optimal ramp within the planner's limits (two ticks of discretisation)
    assert rest_s - ramp_s <= stop_time_bound_s(speed, ramp_acceleration, ramp_jerk) + 2e-3
    assert np.all(zero[t >= rest_s][:700]), "the command left zero again"
    acc_n, jerk_n = accelerations(trace)
    after = t[1:] > last_sample_s
    assert acc_n[after].max() <= acceleration_bound
    assert jerk_n[after[1:]].max() <= JERK_BOUND
    overrun_bound = (speed * ((STREAMER.target_fill + 1) * SAMPLE_PERIOD_S
                              + STREAMER.hold_timeout_s) + speed**2 / (2 * ramp_acceleration)
                     + FRANKY_SIM_TRAVEL_LOSS * 0.03 + FRANKY_SIM_SAG_M)
    rest = fk[t > rest_s + 0.2]
    overrun = float(np.linalg.norm(rest[-1] - a["sent_base_m"][-1]))
    assert overrun < overrun_bound, (f"ran {overrun * 1e3:.2f} mm past the last reference "
                                     f"(bound {overrun_bound * 1e3:.2f} mm)")
    drift = np.max(np.linalg.norm(rest - rest[0], axis=1))
    assert drift < FRANKY_SIM_SAG_M, f"moved {drift * 1e6:.0f} µm while at rest"
    assert trace.counters["errors"] == 0 and trace.last_error == ""
    assert trace.counters["missed_ticks"] == 0


def test_reference_step_beyond_the_limits_is_clamped_and_reached_never_an_aborted_motion(
        lockstep_sim: FrankySim) -> None:
    """A 30 mm jump of the reference (6 m/s between two samples): rejected as infeasible until
    the robot could have travelled it, then played within the envelope, and the end effector
    arrives — the motion never ends on the way. With drift_policy 'measured' the playout
    resumes on the new reference and the drift correction (gain g, at most v) brings the end
    effector there: from a distance d it is within ε after (d − v/g)/v + ln(v/(g·ε))/g."""
    step_m, step_at_s, epsilon_m = 0.03, 0.2, 1e-3
    gain, v_max = STREAMER.drift_gain_per_s, STREAMER.max_drift_correction_m_s
    responses_before = lockstep_sim.log().count("status=kSuccess")
    with fr3_lockstep(sim=lockstep_sim) as run:
        loop = LockstepLoop(run, CONFIG)
        p0 = loop.start_base_m
        trace = play(loop, lambda t: None if t > step_at_s + 1.2 else
                     np.array([0.0, 0.0, -step_m if t > step_at_s else 0.0]), after_s=0.0,
                     finish=False)
        log_while_moving = run.sim.log()
        loop.finish()
    assert_clean_motion(trace)
    assert trace.counters["clamps"] > 0 or trace.counters["rejected"] > 0, trace.counters
    a = trace.arrays()
    t, fk, playout = a["t_s"], a["fk_base_m"], a["reference_base_m"]
    target_z = p0[2] - step_m
    resumed = np.flatnonzero(np.abs(playout[:, 2] - target_z) < 1e-6)
    assert len(resumed), "the playout never took the step"
    distance = abs(fk[resumed[0]][2] - target_z)
    within = np.abs(fk[:, 2] - target_z) < epsilon_m
    arrived = np.flatnonzero(~within)[-1] + 1  # from here on within ε
    assert arrived < len(t) - 100, "the end effector did not settle on the step"
    bound_s = max(distance - v_max / gain, 0.0) / v_max + np.log(v_max / (gain * epsilon_m)) / gain
    took_s = t[arrived] - t[resumed[0]]
    assert took_s <= bound_s + 0.05, (f"{took_s:.3f} s from the resumed playout to within "
                                      f"1 mm of the step (bound {bound_s:.3f} s + franky-sim)")
    speeds = np.linalg.norm(a["twist_base"][:, :3], axis=1)
    assert speeds.max() <= VELOCITY_BOUND
    acc_n, jerk_n = accelerations(trace)
    assert acc_n.max() <= ACCELERATION_BOUND and jerk_n.max() <= JERK_BOUND
    # franky-sim answers the Move only when the motion ends: not before the stop request
    assert log_while_moving.count("status=kSuccess") == responses_before
    assert "kAborted" not in log_while_moving and "kPreempted" not in log_while_moving


def test_stop_request_at_full_speed_ramps_to_rest_within_the_limits_and_ends_with_motion_finished(
        lockstep_sim: FrankySim) -> None:
    responses_before = lockstep_sim.log().count("status=kSuccess")
    with fr3_lockstep(sim=lockstep_sim) as run:
        loop = LockstepLoop(run, CONFIG)
        # stop at 0.5 s of a 1 − cos over 1 s: the fastest point (94 mm/s)
        trace = play(loop, lambda t: None if t > 0.5 else
                     np.array([0.0, 0.03 * (1.0 - np.cos(np.pi * t)), 0.0]), after_s=0.0,
                     finish=False)
        stop_tick = len(trace.t_s)
        speed = float(np.abs(trace.twist_base[-1][:3]).max())
        loop.finish()
        assert loop.loop.finished
        stats = loop.loop.streamer.stats
        final = run.backend.state
    assert speed > 0.08, f"stopped at {speed * 1e3:.0f} mm/s, not at full speed"
    ramp_acceleration, ramp_jerk, acceleration_bound = _stop_bounds(stats)
    acc_n, jerk_n = accelerations(trace)
    assert acc_n[stop_tick - 1:].max() <= acceleration_bound
    assert jerk_n[stop_tick - 2:].max() <= JERK_BOUND
    assert np.all(trace.twist_base[-1] == 0.0)
    ramp_s = (len(trace.t_s) - stop_tick) * 1e-3
    assert ramp_s <= stop_time_bound_s(speed, ramp_acceleration, ramp_jerk) + 2e-3
    assert final.robot_mode == "idle" and final.error is None
    assert trace.counters["errors"] == 0 and trace.last_error == ""
    log = lockstep_sim.log()
    assert log.count("status=kSuccess") == responses_before + 1, log[-2000:]
    assert "kAborted" not in log and "kPreempted" not in log


def test_pendulum_push_swings_the_reference_and_the_simulated_robot_meets_its_peak(
        lockstep_sim: FrankySim) -> None:
    """The haptic loop on franky-sim, all on robot time, through the system harness
    (harness/system_sim.py with the lockstep FR3 as its robot rig): mbs_sim's core (SimSession:
    the pendulum, the effort filter) takes the wrench the loop publishes at 250 Hz — franky-sim
    estimates none, so the loop subtracts a scripted 5 N push along +x
    (franka.simulated_user_wrench) — and streams the pendulum tip at 200 Hz; the simulated FR3
    follows it."""
    push = ScriptedPush((5.0, 0.0, 0.0), 0.3, 0.3)
    config = loop_config(franka=FrankaConfig(simulated_user_wrench=True))
    scenario = Scenario(duration_s=1.8, push=push, loop=config,
                        effort=EffortFilterConfig(calibration_samples=50))
    with fr3_lockstep(franka=config.franka, sim=lockstep_sim) as rig:
        r = run(scenario, rig=rig)
    assert r.counters["missed_ticks"] == 0 and r.fault == "", (r.counters, r.fault)
    sent = r.sample_position_base_m
    assert len(sent) > 200, f"mbs_sim's core sent {len(sent)} samples"
    swing = sent[:, 0] - sent[0, 0]
    assert swing.max() > 0.02, f"the push moved the reference {swing.max() * 1e3:.2f} mm"
    peak = int(np.argmax(swing))
    assert peak < len(swing) - 20, "the swing had not turned back within the run"
    moved = r.measured_base_m[:, 0] - sent[0, 0]
    tube_bound = FRANKY_SIM_TRAVEL_LOSS * swing.max() + FRANKY_SIM_SAG_M
    assert moved.max() > swing.max() - tube_bound, (
        f"the robot reached {moved.max() * 1e3:.2f} mm of the {swing.max() * 1e3:.2f} mm peak")
    tube = distance_to_polyline(r.measured_base_m[r.t_s >= r.sample_sent_s[0]], sent)
    assert tube.max() < tube_bound, f"left the reference path by {tube.max() * 1e3:.2f} mm"
    speeds = np.linalg.norm(r.twist_base[:, :3], axis=1)
    assert speeds.max() <= VELOCITY_BOUND


def test_the_joint_map_reads_franky_sims_commanded_joints_where_it_resolves_the_command(
        lockstep_sim: FrankySim) -> None:
    """The loop maps the joint limits at libfranka's q_d (RobotState.q_d_rad): pylibfranka
    reads it from franky-sim's state, a configuration beside the measured one, not a default."""
    with fr3_lockstep(sim=lockstep_sim) as run:
        loop = LockstepLoop(run, CONFIG)
        trace = play(loop, smooth_steps([np.array([0.0, 0.02, 0.0])], 0.3, 0.1), after_s=0.1)
        state = loop.loop.state
    assert_clean_motion(trace)
    assert state.q_d_rad is not None
    assert np.abs(state.q_d_rad - state.q_rad).max() < 0.02, state.q_d_rad - state.q_rad
    assert np.abs(state.q_d_rad).max() > 0.1  # the ready pose, not zeros
