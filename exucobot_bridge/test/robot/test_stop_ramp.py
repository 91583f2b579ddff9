"""The stop ramp brings any feasible command to rest within the limits the robot judges."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from exucobot_bridge.robot.stop_ramp import stop_ramp
from exucobot_bridge.trajectory.limit_profiles import FR3, PANDA

DT = 1e-3


def judged_peaks(twist0: np.ndarray, accel0: np.ndarray, ramp: np.ndarray) -> np.ndarray:
    """Peak norms [v_t, v_r, a_t, a_r, j_t, j_r] of the ramp judged by backward Euler."""
    seq = np.vstack([twist0 - accel0 * DT, twist0, ramp, np.zeros((1, 6))])
    accel = np.diff(seq, axis=0) / DT
    jerk = np.diff(accel, axis=0) / DT

    def peaks(x: np.ndarray) -> list[float]:
        return [np.linalg.norm(x[:, :3], axis=1).max(), np.linalg.norm(x[:, 3:], axis=1).max()]

    return np.array(peaks(ramp) + peaks(accel[1:]) + peaks(jerk))


vec3 = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3)


@settings(max_examples=60, deadline=None)
@given(vec3, vec3, vec3, vec3, st.sampled_from([PANDA, FR3]))
def test_ramp_ends_at_rest_without_breaking_a_cartesian_limit(v_t, v_r, a_t, a_r, limits) -> None:
    twist0 = np.concatenate([np.array(v_t) * 0.5, np.array(v_r) * 0.8])
    accel0 = np.concatenate([np.array(a_t) * 4.0, np.array(a_r) * 8.0])
    ramp = stop_ramp(twist0, accel0, limits)
    assert np.all(ramp[-1] == 0.0)
    lim = np.array(
        [
            limits.translation_velocity_m_s,
            limits.rotation_velocity_rad_s,
            limits.translation_acceleration_m_s2,
            limits.rotation_acceleration_rad_s2,
            limits.translation_jerk_m_s3,
            limits.rotation_jerk_rad_s3,
        ]
    )
    assert np.all(judged_peaks(twist0, accel0, ramp) <= lim)


def test_ramp_from_rest_is_a_single_zero_command() -> None:
    assert np.array_equal(stop_ramp(np.zeros(6), np.zeros(6), PANDA), np.zeros((1, 6)))


def test_ramp_from_half_a_metre_per_second_takes_less_than_a_quarter_second() -> None:
    ramp = stop_ramp(np.array([0.5, 0, 0, 0, 0, 0]), np.zeros(6), PANDA)
    assert 0.05 < len(ramp) * DT < 0.25
    assert np.all(np.diff(ramp[:, 0]) <= 1e-12)  # decelerates monotonically
