from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from exucobot_bridge.effort import (
    EffortFilter,
    EffortFilterConfig,
    FilterState,
    RejectReason,
    soft_deadband,
)
from exucobot_bridge.errors import ConfigError

# thesis Table 3.1: static wrench offsets [fx, fy, fz (N), tx, ty, tz (N·m)] at three poses
TABLE_3_1_OFFSETS = {
    "pose 1": (0.888, -0.788, 0.960, -0.159, 0.181, 0.179),
    "pose 2": (1.415, -0.022, 0.775, 0.136, -0.227, -0.036),
    "pose 3": (0.482, 1.616, -1.646, 0.628, -0.166, -0.011),
}
# thesis: noise σ 0.007-0.03 N and 0.001-0.005 N·m; take the upper ends
NOISE_SIGMA = np.array([0.03, 0.03, 0.03, 0.005, 0.005, 0.005])
PERIOD_NS = 33_333_333  # 30 Hz, like franka_ros F_ext


def feed(effort_filter, wrench, stamp_ns, rotation=None):
    wrench = np.asarray(wrench, dtype=float)
    return effort_filter.update(wrench[:3], wrench[3:], stamp_ns, rotation)


def calibrated_filter(offset, config=None, seed=0, noise=True):
    """A filter calibrated on samples around ``offset``; returns (filter, next stamp)."""
    effort_filter = EffortFilter(config or EffortFilterConfig())
    rng = np.random.default_rng(seed)
    sigma = NOISE_SIGMA if noise else np.zeros(6)
    stamp = 0
    for _ in range(effort_filter.config.calibration_samples):
        feed(effort_filter, np.asarray(offset) + rng.normal(0.0, sigma), stamp)
        stamp += PERIOD_NS
    assert effort_filter.state is FilterState.RUNNING
    return effort_filter, stamp


@pytest.mark.parametrize("pose", sorted(TABLE_3_1_OFFSETS))
def test_calibration_removes_the_static_offsets_of_thesis_table_3_1(pose):
    offset = TABLE_3_1_OFFSETS[pose]
    effort_filter, stamp = calibrated_filter(offset, seed=hash(pose) % 1000)
    rng = np.random.default_rng(42)
    for _ in range(600):  # 20 s untouched after calibration
        feed(effort_filter, np.asarray(offset) + rng.normal(0.0, NOISE_SIGMA), stamp)
        out = effort_filter.output(stamp)
        assert out.fresh
        assert out.force_base_n == (0.0, 0.0, 0.0)
        assert out.torque_base_nm == (0.0, 0.0, 0.0)
        stamp += PERIOD_NS
    np.testing.assert_allclose(effort_filter.calibration.offset, offset, atol=0.01)


def test_threshold_is_the_noise_band_times_the_safety_factor():
    effort_filter = EffortFilter(EffortFilterConfig(calibration_samples=3, safety_factor=10.0))
    for stamp, fx in enumerate([1.0, 1.2, 0.9]):
        feed(effort_filter, [fx, 0, 0, 0, 0, 0], stamp)
    result = effort_filter.calibration
    assert result.offset[0] == pytest.approx(31 / 30)
    assert result.threshold[0] == pytest.approx(3.0)
    assert result.threshold[1] == 0.0


def test_a_fixed_threshold_replaces_the_calibrated_one_on_its_axes_only():
    config = EffortFilterConfig(calibration_samples=3, safety_factor=10.0,
                                deadband_threshold=(0.5, -1.0, -1.0, -1.0, -1.0, 0.2))
    effort_filter = EffortFilter(config)
    for stamp, (fx, fy) in enumerate([(1.0, 0.1), (1.2, 0.3), (0.9, 0.2)]):
        feed(effort_filter, [fx, fy, 0, 0, 0, 0], stamp)
    assert effort_filter.calibration.threshold == pytest.approx((0.5, 2.0, 0.0, 0.0, 0.0, 0.2))
    feed(effort_filter, [1.0 + 31 / 30, 0.2, 0, 0, 0, 0], 3)  # a 1 N push on x
    assert effort_filter.output(3).force_base_n[0] == pytest.approx(-0.5)


@pytest.mark.parametrize("bad", [(1.0,) * 5, (1.0, 1.0, 1.0, 1.0, 1.0, float("nan"))])
def test_a_bad_fixed_threshold_is_named(bad):
    with pytest.raises(ConfigError, match=r"deadband_threshold must be 6 finite numbers"):
        EffortFilterConfig(deadband_threshold=bad)


def test_output_is_zero_while_calibrating():
    effort_filter = EffortFilter(EffortFilterConfig(calibration_samples=10))
    for stamp in range(9):
        feed(effort_filter, [20.0, 0, 0, 0, 0, 0], stamp)
        assert effort_filter.output(stamp).force_base_n == (0.0, 0.0, 0.0)
    assert effort_filter.state is FilterState.CALIBRATING
    assert effort_filter.calibration_progress == (9, 10)


def test_a_push_is_reported_negated_minus_offset_and_threshold():
    offset = TABLE_3_1_OFFSETS["pose 1"]
    effort_filter, stamp = calibrated_filter(offset)
    calibration = effort_filter.calibration
    # the robot reports +10 N in y while compensating a user push of -10 N in y
    feed(effort_filter, np.asarray(offset) + np.array([0, 10.0, 0, 0, 0, 0]), stamp)
    force = effort_filter.output(stamp).force_base_n
    assert force[0] == 0.0 and force[2] == 0.0
    expected = offset[1] + 10.0 - calibration.offset[1] - calibration.threshold[1]
    assert force[1] == pytest.approx(-expected, abs=1e-9)
    assert 8.0 < expected < 10.0  # threshold of a few noise bands, offset removed


def test_wrench_is_rotated_from_the_sensor_frame_into_the_base_frame():
    effort_filter, stamp = calibrated_filter([0.0] * 6, noise=False)
    rotation_base_from_sensor = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    feed(effort_filter, [10.0, 0, 0, 0, 0, 0], stamp, rotation_base_from_sensor)
    force = np.array(effort_filter.output(stamp).force_base_n)
    assert force[0] == pytest.approx(0.0, abs=1e-12)
    assert force[1] == pytest.approx(-10.0)  # sensor +x is base +y, negated


def test_recalibrate_adopts_a_new_offset():
    effort_filter, stamp = calibrated_filter(TABLE_3_1_OFFSETS["pose 1"])
    effort_filter.recalibrate()
    assert effort_filter.state is FilterState.CALIBRATING
    new_offset = np.asarray(TABLE_3_1_OFFSETS["pose 3"])
    for _ in range(effort_filter.config.calibration_samples):
        feed(effort_filter, new_offset, stamp)
        stamp += PERIOD_NS
    feed(effort_filter, new_offset, stamp)
    np.testing.assert_allclose(effort_filter.output(stamp).force_base_n, 0.0, atol=1e-12)
    np.testing.assert_allclose(effort_filter.calibration.offset, new_offset)


def test_force_above_the_maximum_is_clamped_keeping_its_direction():
    config = EffortFilterConfig(safety_factor=0.0)
    effort_filter, stamp = calibrated_filter([0.0] * 6, config, noise=False)
    feed(effort_filter, [-36.0, -48.0, 0.0, 0, 0, 0], stamp)  # |f| = 60 N
    force = np.array(effort_filter.output(stamp).force_base_n)
    assert np.linalg.norm(force) == pytest.approx(40.0)
    np.testing.assert_allclose(force / 40.0, [0.6, 0.8, 0.0], atol=1e-12)


def test_a_500_newton_spike_is_rejected_counted_and_keeps_the_previous_output():
    config = EffortFilterConfig(safety_factor=0.0)
    effort_filter, stamp = calibrated_filter([0.0] * 6, config, noise=False)
    feed(effort_filter, [0, -5.0, 0, 0, 0, 0], stamp)
    result = feed(effort_filter, [0, -500.0, 0, 0, 0, 0], stamp + PERIOD_NS)
    assert not result.accepted
    assert result.reason is RejectReason.SPIKE
    assert "500.0 N exceeds spike_force_n" in result.detail
    assert effort_filter.output(stamp + PERIOD_NS).force_base_n == pytest.approx((0, 5.0, 0))
    assert effort_filter.rejections == {"spike": 1}


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_samples_are_rejected_with_their_reason(bad):
    effort_filter = EffortFilter()
    result = feed(effort_filter, [0, bad, 0, 0, 0, 0], 0)
    assert result.reason is RejectReason.NON_FINITE
    assert effort_filter.rejections == {"non_finite": 1}
    assert effort_filter.calibration_progress[0] == 0  # not taken into the calibration


def test_a_wrench_with_the_wrong_shape_is_rejected():
    result = EffortFilter().update([1.0, 2.0], [0.0, 0.0, 0.0, 0.0], 0)
    assert result.reason is RejectReason.BAD_SHAPE


def test_output_becomes_zero_when_the_wrench_is_stale():
    config = EffortFilterConfig(safety_factor=0.0, stale_timeout_s=0.1)
    effort_filter, stamp = calibrated_filter([0.0] * 6, config, noise=False)
    feed(effort_filter, [0, -5.0, 0, 0, 0, 0], stamp)
    assert effort_filter.output(stamp + 99_000_000).fresh
    stale = effort_filter.output(stamp + 101_000_000)
    assert not stale.fresh
    assert stale.force_base_n == (0.0, 0.0, 0.0)


def test_output_is_zero_before_any_sample_arrives():
    out = EffortFilter().output(10**12)
    assert not out.fresh and out.force_base_n == (0.0, 0.0, 0.0)


def test_low_pass_reaches_63_percent_of_a_step_after_one_time_constant():
    config = EffortFilterConfig(safety_factor=0.0, lowpass_cutoff_hz=5.0)
    effort_filter, stamp = calibrated_filter([0.0] * 6, config, noise=False)
    feed(effort_filter, [0.0] * 6, stamp)
    step_ns = 1_000_000
    tau_s = 1.0 / (2 * np.pi * 5.0)
    n_steps = round(tau_s * 1e9 / step_ns)
    for k in range(1, n_steps + 1):
        feed(effort_filter, [0, -10.0, 0, 0, 0, 0], stamp + k * step_ns)
    force_y = effort_filter.output(stamp + n_steps * step_ns).force_base_n[1]
    assert force_y == pytest.approx(10.0 * (1 - np.exp(-n_steps * step_ns * 1e-9 / tau_s)))
    assert force_y == pytest.approx(6.32, abs=0.05)


@given(
    x=st.floats(-100.0, 100.0),
    dx=st.floats(-1.0, 1.0),
    threshold=st.floats(0.0, 10.0),
)
def test_soft_deadband_is_continuous_without_a_jump_at_the_threshold(x, dx, threshold):
    y0 = float(soft_deadband(x, threshold))
    y1 = float(soft_deadband(x + dx, threshold))
    assert abs(y1 - y0) <= abs(dx) + 1e-12
    assert abs(y0) <= abs(x)
    if abs(x) <= threshold:
        assert y0 == 0.0
    else:
        assert y0 == pytest.approx(np.sign(x) * (abs(x) - threshold))


@given(
    force_y=st.floats(-60.0, 60.0),
    dforce=st.floats(-0.5, 0.5),
)
def test_pipeline_output_changes_no_more_than_its_input(force_y, dforce):
    effort_filter, stamp = calibrated_filter(TABLE_3_1_OFFSETS["pose 2"])
    offset = np.asarray(TABLE_3_1_OFFSETS["pose 2"])
    feed(effort_filter, offset + np.array([0, force_y, 0, 0, 0, 0]), stamp)
    a = np.array(effort_filter.output(stamp).force_base_n)
    feed(effort_filter, offset + np.array([0, force_y + dforce, 0, 0, 0, 0]), stamp + 1)
    b = np.array(effort_filter.output(stamp + 1).force_base_n)
    assert np.linalg.norm(b - a) <= abs(dforce) + 1e-9
    assert np.linalg.norm(b) <= 40.0 + 1e-9


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("calibration_samples", 1, "calibration_samples must be >= 2"),
        ("safety_factor", -1.0, "safety_factor must be >= 0"),
        ("max_force_n", 0.0, "max_force_n must be > 0"),
        ("spike_force_n", 30.0, r"spike_force_n \(30.0\) must be > max_force_n"),
        ("stale_timeout_s", float("nan"), "stale_timeout_s must be finite"),
        ("lowpass_cutoff_hz", -2.0, "lowpass_cutoff_hz must be > 0 or None"),
    ],
)
def test_invalid_config_names_the_field(field, value, message):
    with pytest.raises(ConfigError, match=message):
        EffortFilterConfig(**{field: value})


def test_a_burst_of_samples_counts_with_the_mean_then_the_latest_is_held_until_stale():
    """A starved subscriber takes several samples at once: the step applies their mean (the
    push's share of the interval), not only the last; without new samples the latest holds
    until stale_timeout_s."""
    effort_filter, stamp = calibrated_filter((0.0,) * 6, noise=False)
    config = effort_filter.config
    push = 10.0  # N on -x as the robot reports it: +x for the user (negate)
    for fx in (-push, -push, -push, 0.0):  # a burst: three push samples and a release
        feed(effort_filter, (fx, 0, 0, 0, 0, 0), stamp)
    out = effort_filter.take(stamp)
    deadbanded = push - 0.0  # noise-free calibration: a zero threshold
    assert out.fresh and out.force_base_n[0] == pytest.approx(0.75 * deadbanded)
    held = effort_filter.take(stamp + 1_000_000)
    assert held.fresh and held.force_base_n == (0.0, 0.0, 0.0)  # the latest: the release
    feed(effort_filter, (-push, 0, 0, 0, 0, 0), stamp)
    assert effort_filter.take(stamp).force_base_n[0] == pytest.approx(deadbanded)  # one: itself
    assert effort_filter.take(stamp + 1_000_000).force_base_n[0] == pytest.approx(deadbanded)
    stale = effort_filter.take(stamp + int(config.stale_timeout_s * 1e9) + 1)
    assert not stale.fresh and stale.force_base_n == (0.0, 0.0, 0.0)
