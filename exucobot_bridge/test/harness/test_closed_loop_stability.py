"""The haptic loop with all three translational axes free: why it oscillated, and that it no
longer does (docs/stability.md). Deterministic runs of the whole loop in simulated time
(harness/system_sim.py) with the Exudyn pendulum (6 kg tip), each 6 s of robot time."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exucobot_bridge.analysis.swing import log_decrement
from exucobot_bridge.bundled_models.pendulum import theory
from exucobot_bridge.effort import EffortFilterConfig
from exucobot_bridge.effort.inertia_compensation import InertiaCompensationConfig
from exucobot_bridge.harness.scenario import Links, Scenario
from exucobot_bridge.harness.system_sim import SystemRun, run
from exucobot_bridge.harness.transport import LinkConfig
from exucobot_bridge.loop.loop_config import LoopConfig, ScriptedPush
from exucobot_bridge.robot.mock_panda import MockPandaConfig
from exucobot_bridge.simulation.sim_session import SimSessionConfig

DIAGONAL_PUSH = ScriptedPush((4.0, 4.0, 4.0), start_s=0.5, duration_s=0.3)  # after 1st sample
SWING_FROM_S = 2.0  # after the push has ended
PREDICTED = theory().log_decrement  # 0.474 for the thesis pendulum
UNMODELLED_KG = 12.0  # twice the simulated tip mass
ROS_DELAY_MS = 25  # each way; with buffer and robot lag about the thesis's measured latency


def run_with(mass_kg: float, compensated_kg: float | None, delay_ms: int = 1) -> SystemRun:
    loop = LoopConfig(realtime=False, mock=MockPandaConfig(mass_kg=mass_kg))
    if compensated_kg is not None:
        loop = LoopConfig(realtime=False, mock=MockPandaConfig(mass_kg=mass_kg),
                          inertia_compensation=InertiaCompensationConfig.isotropic(compensated_kg))
    link = LinkConfig(delay_mean_s=delay_ms * 1e-3)
    # the rates of the thesis's setup: 100 Hz samples, the wrench at 30 Hz
    return run(Scenario(duration_s=6.0, push=DIAGONAL_PUSH, loop=loop,
                        links=Links(reference=link, wrench=link),
                        session=SimSessionConfig(sample_rate_hz=100.0), wrench_rate_hz=30.0,
                        effort=EffortFilterConfig(calibration_samples=30)))


def displacement_m(result: SystemRun) -> np.ndarray:
    return result.measured_base_m - result.measured_base_m[0]


def horizontal_log_decrements(result: SystemRun) -> tuple[float, float]:
    d = displacement_m(result)
    return (log_decrement(result.t_s, d[:, 0], SWING_FROM_S),
            log_decrement(result.t_s, d[:, 1], SWING_FROM_S))


def test_uncompensated_mass_twice_the_simulated_one_makes_the_delayed_loop_swing_grow():
    """The loop is unstable: every reference sample admitted against the robot's limits and
    followed within the joint limits of each configuration (over_limit_policy), the model,
    driven by its own delayed inertia, pushes the knob harder than the robot's collision
    reflex threshold within the first swing after the push -- the robot stops within its
    limits, the fault named, not a joint limit. The compensated case below, the same push,
    decays at the predicted rate without a fault. (Within the fixed 1.5 m/s² envelope the
    growth ended in a limit cycle at the envelope instead; before that, samples beyond it were
    dropped and the swing read as growing. A log decrement of this run's swing was asserted
    here once: it was taken across the trace frozen by the reflex, a verdict that could not
    fail.)"""
    result = run_with(UNMODELLED_KG, compensated_kg=0.0, delay_ms=ROS_DELAY_MS)
    assert result.counters["clamps"] > 0 and result.counters["rejected"] == 0
    assert result.fault.startswith("cartesian_reflex"), result.fault
    d = displacement_m(result)
    moving = np.flatnonzero(np.linalg.norm(np.diff(d, axis=0), axis=1) > 1e-7)
    stopped_s = result.t_s[moving[-1]]
    push_end_s = result.model_start_s + DIAGONAL_PUSH.start_s + DIAGONAL_PUSH.duration_s
    # the loop's own swing tripped the reflex, after the push, while the swing was large
    assert push_end_s + 0.1 < stopped_s < SWING_FROM_S + theory().damped_period_s, stopped_s
    swing = np.linalg.norm(d[:, 0:2], axis=1)
    assert swing[moving[-1]] > 0.5 * swing.max(), (swing[moving[-1]], swing.max())


def test_inertia_compensation_of_the_same_mass_makes_the_same_case_decay_as_the_damping_predicts():
    result = run_with(UNMODELLED_KG, compensated_kg=UNMODELLED_KG, delay_ms=ROS_DELAY_MS)
    assert result.counters["errors"] == 0
    for decrement in horizontal_log_decrements(result):
        assert decrement == pytest.approx(PREDICTED, rel=0.03)
    after_push = result.t_s > SWING_FROM_S
    assert abs(result.applied_force_base_n[after_push]).max() < 0.5


def test_a_diagonal_push_swings_all_three_axes_and_decays_at_the_predicted_log_decrement():
    result = run(Scenario(duration_s=6.0, push=DIAGONAL_PUSH))
    assert result.counters["errors"] == 0
    d = displacement_m(result)
    decrement_x, decrement_y = horizontal_log_decrements(result)
    assert decrement_x == pytest.approx(PREDICTED, rel=0.03)
    assert decrement_y == pytest.approx(PREDICTED, rel=0.03)
    # z moves only through the rod's rotation (l(1 - cos θ)), twice per swing, and dies out too
    swing = result.t_s > SWING_FROM_S
    assert abs(d[swing, 0]).max() > 0.01 and abs(d[swing, 1]).max() > 0.01
    z = d[:, 2]
    late = result.t_s > result.t_s[-1] - 1.5
    assert abs(z[swing]).max() > 5e-4
    assert abs(z[late]).max() < 0.5 * abs(z[swing]).max()
    assert math.isfinite(result.model_start_s)
