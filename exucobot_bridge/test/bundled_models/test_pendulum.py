from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.bundled_models import pendulum
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.model import InteractiveModel, ModelConfig


def record_tip(model: InteractiveModel, duration_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Tip positions (n, 3) and times (n,) at every step over ``duration_s``."""
    n_steps = round(duration_s / model.step_size_s)
    positions = np.empty((n_steps, 3))
    times = np.empty(n_steps)
    for k in range(n_steps):
        model.step(1)
        state = model.uip_state()
        positions[k] = state.position_m
        times[k] = state.sim_time_s
    return positions, times


def upward_zero_crossings(times: np.ndarray, signal: np.ndarray) -> np.ndarray:
    index = np.nonzero((signal[:-1] < 0.0) & (signal[1:] >= 0.0))[0]
    fraction = -signal[index] / (signal[index + 1] - signal[index])
    return times[index] + fraction * (times[index + 1] - times[index])


def positive_peaks(signal: np.ndarray) -> np.ndarray:
    index = np.nonzero((signal[1:-1] > signal[:-2]) & (signal[1:-1] >= signal[2:]))[0] + 1
    return signal[index[signal[index] > 0.0]]


def test_tip_starts_at_rest_half_a_metre_below_the_pivot():
    state = InteractiveModel.load("pendulum").uip_state()
    np.testing.assert_allclose(state.position_m, [0.0, 0.0, -0.5], atol=1e-12)
    np.testing.assert_allclose(state.velocity_m_s, 0.0, atol=1e-12)


def test_undamped_period_matches_small_angle_theory_and_stays_in_its_plane():
    angle_rad = 0.05
    params = {"damping_nms_rad": 0.0, "initial_angle_x_rad": angle_rad}
    model = InteractiveModel.load("pendulum", params)
    positions, times = record_tip(model, 4.5)
    crossings = upward_zero_crossings(times, positions[:, 1])
    assert len(crossings) >= 3
    period_s = float(np.mean(np.diff(crossings)))
    theory = pendulum.theory(params)
    # finite-amplitude correction T(θ0) ≈ T0 (1 + θ0²/16) is 0.016 % here
    assert period_s == pytest.approx(2 * np.pi / theory.natural_frequency_rad_s, rel=2e-3)
    assert period_s == pytest.approx(1.42, abs=0.01)  # thesis Fig. 3.10: about 1.4 s
    # state bound: the swing never exceeds its initial amplitude, never leaves the yz-plane,
    # and the rod length is kept
    amplitude_m = 0.5 * np.sin(angle_rad)
    assert np.max(np.abs(positions[:, 1])) <= amplitude_m * (1 + 1e-6)
    assert np.max(np.abs(positions[:, 0])) < 1e-12
    np.testing.assert_allclose(np.linalg.norm(positions, axis=1), 0.5, atol=1e-8)


def test_rotational_damping_decays_the_swing_with_the_predicted_log_decrement():
    params = {"initial_angle_x_rad": 0.1}
    model = InteractiveModel.load("pendulum", params)
    positions, times = record_tip(model, 4.5)
    peaks = positive_peaks(positions[:, 1])
    assert len(peaks) >= 3
    log_decrement = float(np.mean(np.log(peaks[:-1] / peaks[1:])))
    theory = pendulum.theory(params)
    assert theory.damping_ratio == pytest.approx(0.075, abs=0.001)
    assert log_decrement == pytest.approx(theory.log_decrement, rel=0.03)
    crossings = upward_zero_crossings(times, positions[:, 1])
    assert float(np.mean(np.diff(crossings))) == pytest.approx(theory.damped_period_s, rel=2e-3)


@pytest.mark.parametrize(
    ("force_mbs_n", "axis", "sign"),
    [((0.0, 5.0, 0.0), 1, +1), ((-5.0, 0.0, 0.0), 0, -1), ((3.0, -4.0, 0.0), 1, -1)],
)
def test_a_force_pushes_the_tip_in_its_direction(force_mbs_n, axis, sign):
    model = InteractiveModel.load("pendulum")
    model.set_wrench(force_mbs_n)
    model.advance_to(0.2)
    state = model.uip_state()
    assert sign * state.position_m[axis] > 1e-3
    assert sign * state.velocity_m_s[axis] > 0.0
    assert state.position_m[2] > -0.5  # the tip rises on its sphere


def test_pushing_in_x_and_y_swings_the_pendulum_in_three_dimensions():
    model = InteractiveModel.load("pendulum")
    model.set_wrench([4.0, 3.0, 0.0])
    model.advance_to(0.3)
    position = model.uip_state().position_m
    assert position[0] > 0.0 and position[1] > 0.0
    assert position[1] / position[0] == pytest.approx(0.75, rel=1e-3)


def test_locking_x_zeroes_the_force_along_x_and_keeps_the_tip_in_the_yz_plane():
    model = InteractiveModel.load("pendulum", config=ModelConfig(locked_axes=("x",)))
    model.set_wrench([5.0, 5.0, 0.0])
    np.testing.assert_array_equal(model.applied_force_mbs_n, [0.0, 5.0, 0.0])
    model.advance_to(0.5)
    position = model.uip_state().position_m
    assert abs(position[0]) < 1e-12
    assert position[1] > 1e-3


def test_acceleration_readout_matches_the_finite_difference_of_velocity():
    model = InteractiveModel.load("pendulum", {"initial_angle_x_rad": 0.2})
    model.advance_to(0.05)  # near the turning point, |a| ≈ g sin(0.2) ≈ 1.9 m/s²
    before = model.uip_state()
    model.step(1)
    middle = model.uip_state()
    model.step(1)
    after = model.uip_state()
    finite_difference = (after.velocity_m_s - before.velocity_m_s) / (2 * model.step_size_s)
    np.testing.assert_allclose(middle.acceleration_m_s2, finite_difference, atol=2e-3)
    assert np.linalg.norm(middle.acceleration_m_s2) > 1.5


def test_an_unknown_pendulum_parameter_is_rejected_listing_the_valid_ones():
    with pytest.raises(ConfigError, match=r"unknown parameter\(s\) lenght_m; valid: .*length_m"):
        InteractiveModel.load("pendulum", {"lenght_m": 0.4})


def test_a_negative_rod_length_is_rejected_naming_it():
    with pytest.raises(ConfigError, match="length_m must be > 0"):
        InteractiveModel.load("pendulum", {"length_m": -0.5})
