"""The haptic loop with all three translational axes free: why it oscillated, and that it no
longer does (docs/stability.md). Deterministic lockstep runs of the real ControlLoop + MockPanda
against the Exudyn pendulum (6 kg tip), each 8 s of robot time."""

from __future__ import annotations

import math

import pytest

from exucobot_bridge.bundled_models.pendulum import theory
from exucobot_bridge.effort.inertia_compensation import InertiaCompensationConfig
from exucobot_bridge.harness.closed_loop_sim import (
    ClosedLoopConfig,
    ClosedLoopResult,
    log_decrement,
    simulate,
)
from exucobot_bridge.loop.loop_config import LoopConfig, ScriptedPush
from exucobot_bridge.robot.mock_panda import MockPandaConfig

DIAGONAL_PUSH = ScriptedPush((4.0, 4.0, 4.0), start_s=0.5, duration_s=0.3)  # after 1st sample
SWING_FROM_S = 2.0  # after the push has ended
PREDICTED = theory().log_decrement  # 0.474 for the thesis pendulum
UNMODELLED_KG = 12.0  # twice the simulated tip mass
ROS_DELAY_MS = 25  # each way; with buffer and robot lag about the thesis's measured latency


def run(mass_kg: float, compensated_kg: float | None, delay_ms: int = 1) -> ClosedLoopResult:
    loop = LoopConfig(realtime=False, mock=MockPandaConfig(mass_kg=mass_kg))
    if compensated_kg is not None:
        loop = LoopConfig(realtime=False, mock=MockPandaConfig(mass_kg=mass_kg),
                          inertia_compensation=InertiaCompensationConfig.isotropic(compensated_kg))
    return simulate(ClosedLoopConfig(duration_s=8.0, push=DIAGONAL_PUSH, loop=loop,
                                     sample_delay_ms=delay_ms, wrench_delay_ms=delay_ms))


def horizontal_log_decrements(result: ClosedLoopResult) -> tuple[float, float]:
    d = result.displacement_m()
    return (log_decrement(result.t_s, d[:, 0], SWING_FROM_S),
            log_decrement(result.t_s, d[:, 1], SWING_FROM_S))


def test_uncompensated_mass_twice_the_simulated_one_makes_the_delayed_loop_swing_grow():
    result = run(UNMODELLED_KG, compensated_kg=0.0, delay_ms=ROS_DELAY_MS)
    for decrement in horizontal_log_decrements(result):
        assert decrement < 0.0, f"log decrement {decrement:.3f}: the swing should grow"
    # the model is driven by its own delayed inertia, not by a user: the applied force stays
    # large long after the 0.3 s push ended
    after_push = result.t_s > SWING_FROM_S + 2.0
    assert abs(result.applied_force_base_n[after_push]).max() > 5.0


def test_inertia_compensation_of_the_same_mass_makes_the_same_case_decay_as_the_damping_predicts():
    result = run(UNMODELLED_KG, compensated_kg=UNMODELLED_KG, delay_ms=ROS_DELAY_MS)
    assert result.errors == 0
    for decrement in horizontal_log_decrements(result):
        assert decrement == pytest.approx(PREDICTED, rel=0.03)
    after_push = result.t_s > SWING_FROM_S
    assert abs(result.applied_force_base_n[after_push]).max() < 0.5


def test_a_diagonal_push_swings_all_three_axes_and_decays_at_the_predicted_log_decrement():
    result = simulate(ClosedLoopConfig(push=DIAGONAL_PUSH))
    assert result.errors == 0
    d = result.displacement_m()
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
