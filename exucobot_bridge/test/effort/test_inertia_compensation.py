"""Inertia compensation: removes Λ̂·â with â from the measured positions, and nothing else."""

from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.effort.inertia_compensation import (
    InertiaCompensation,
    InertiaCompensationConfig,
    identify_apparent_mass,
)
from exucobot_bridge.errors import ConfigError

PERIOD_NS = 1_000_000


def test_a_constant_acceleration_is_removed_exactly_after_two_ticks():
    mass = (2.0, 0.5, 0.0, 0.5, 3.0, 0.0, 0.0, 0.0, 1.0)
    comp = InertiaCompensation(InertiaCompensationConfig(mass))
    accel = np.array([0.4, -1.0, 2.0])
    user = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    reported_inertia = np.array(mass).reshape(3, 3) @ accel
    for k in range(5):
        t_s = k * 1e-3
        position = 0.5 * accel * t_s**2
        out = comp.update(k * PERIOD_NS, position, np.concatenate([reported_inertia, [0, 0, 0]])
                          - user)
    np.testing.assert_allclose(out, -user, atol=1e-9)
    np.testing.assert_allclose(comp.acceleration_base_m_s2, accel, rtol=1e-6)


def test_a_tick_whose_time_did_not_advance_keeps_the_estimate():
    comp = InertiaCompensation(InertiaCompensationConfig.isotropic(1.0))
    for k in range(3):
        comp.update(k * PERIOD_NS, [0.5 * (k * 1e-3) ** 2, 0.0, 0.0], np.zeros(6))
    before = comp.acceleration_base_m_s2
    comp.update(2 * PERIOD_NS, [5.0, 0.0, 0.0], np.zeros(6))  # same time, bogus position
    assert comp.acceleration_base_m_s2 == before


def test_zero_mass_passes_the_wrench_through_unchanged():
    comp = InertiaCompensation(InertiaCompensationConfig.isotropic(0.0))
    wrench = np.arange(6.0)
    for k in range(4):
        out = comp.update(k * PERIOD_NS, [k**2 * 1e-3, 0.0, 0.0], wrench)
    np.testing.assert_array_equal(out, wrench)


@pytest.mark.parametrize(("mass", "match"), [
    ((1.0,) * 8, "9 finite numbers"),
    ((1.0, 2.0, 0, 0, 1.0, 0, 0, 0, 1.0), "symmetric"),
    ((-1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0), "positive semi-definite"),
])
def test_an_invalid_mass_matrix_is_refused_with_the_reason(mass, match):
    with pytest.raises(ConfigError, match=match):
        InertiaCompensationConfig(mass)


def test_identification_recovers_an_anisotropic_mass_from_an_excitation():
    rng = np.random.default_rng(1)
    truth = np.array([[5.0, 1.0, 0.0], [1.0, 2.0, 0.3], [0.0, 0.3, 0.5]])
    accel = rng.normal(0.0, 1.0, (2000, 3))
    force = accel @ truth.T + np.array([0.9, -0.8, 1.0]) + rng.normal(0.0, 0.02, (2000, 3))
    np.testing.assert_allclose(np.array(identify_apparent_mass(accel, force)).reshape(3, 3),
                               truth, atol=0.01)


def test_identification_refuses_an_excitation_along_one_axis_only():
    accel = np.zeros((100, 3))
    accel[:, 0] = np.sin(np.arange(100))
    with pytest.raises(ValueError, match="all three axes"):
        identify_apparent_mass(accel, accel)
