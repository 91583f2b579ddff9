"""Effort pipeline in front of the pendulum: static offsets (thesis Table 3.1) must not move it."""

from __future__ import annotations

import numpy as np

from exucobot_bridge.effort import EffortFilter, EffortFilterConfig
from exucobot_bridge.frames import MbsBaseMapping
from exucobot_bridge.model import InteractiveModel

POSE_1_OFFSET = np.array([0.888, -0.788, 0.960, -0.159, 0.181, 0.179])  # thesis Table 3.1
NOISE_SIGMA = np.array([0.03, 0.03, 0.03, 0.005, 0.005, 0.005])
PERIOD_NS = 33_333_333  # 30 Hz F_ext


def run_loop(effort_filter: EffortFilter, duration_s: float, push_n=None) -> np.ndarray:
    """Feed untouched-robot samples at 30 Hz through the filter into the pendulum."""
    model = InteractiveModel.load("pendulum")
    mapping = MbsBaseMapping.from_start_pose([0.4, 0.0, 0.1], model.uip_state().position_m)
    rng = np.random.default_rng(3)
    stamp_ns = 0
    while stamp_ns * 1e-9 < duration_s:
        raw = POSE_1_OFFSET + rng.normal(0.0, NOISE_SIGMA)
        if push_n is not None:
            raw[:3] += push_n
        effort_filter.update(raw[:3], raw[3:], stamp_ns)
        model.set_wrench(mapping.vector_to_mbs(effort_filter.output(stamp_ns).force_array))
        stamp_ns += PERIOD_NS
        model.advance_to(stamp_ns * 1e-9)
    return model.uip_state().position_m


def run_loop_with_push_after(effort_filter, calibration_s, push_y_n):
    model = InteractiveModel.load("pendulum")
    rng = np.random.default_rng(5)
    stamp_ns = 0
    while stamp_ns * 1e-9 < calibration_s + 0.5:
        raw = POSE_1_OFFSET + rng.normal(0.0, NOISE_SIGMA)
        if stamp_ns * 1e-9 >= calibration_s:
            raw[1] += push_y_n
        effort_filter.update(raw[:3], raw[3:], stamp_ns)
        model.set_wrench(effort_filter.output(stamp_ns).force_array)
        stamp_ns += PERIOD_NS
        model.advance_to(stamp_ns * 1e-9)
    return model.uip_state().position_m


def test_calibrated_static_offsets_leave_the_pendulum_at_rest():
    config = EffortFilterConfig(calibration_samples=60)
    effort_filter = EffortFilter(config)
    position = run_loop(effort_filter, 5.0)
    np.testing.assert_allclose(position, [0.0, 0.0, -0.5], atol=1e-12)


def test_without_offset_removal_the_same_offsets_deflect_the_pendulum():
    # control for the test above: a filter that only negates (no offset, no deadband) moves it
    config = EffortFilterConfig(calibration_samples=2, safety_factor=0.0)
    effort_filter = EffortFilter(config)
    effort_filter.update([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], -2)
    effort_filter.update([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], -1)
    position = run_loop(effort_filter, 1.0)
    assert np.linalg.norm(position[:2]) > 5e-3


def test_a_user_push_passes_the_filter_and_swings_the_pendulum_against_the_reported_force():
    effort_filter = EffortFilter(EffortFilterConfig(calibration_samples=60))
    # after 2 s of calibration the robot reports +8 N in y: the user pushes towards -y
    model_position = run_loop_with_push_after(effort_filter, calibration_s=2.0, push_y_n=8.0)
    assert model_position[1] < -0.01
