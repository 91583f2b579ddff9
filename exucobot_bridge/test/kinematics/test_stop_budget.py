"""JointLimitedStop: a stop braking with the budget, in any per-axis split within its shares,
moves no joint beyond `margin` of its acceleration limit as the mock Panda judges it (one 1 ms
tick of its own resolution, backward Euler), the bound is tight, the moving configuration's
term lowers it, and a bad margin is refused by name."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.kinematics.joint_rate_map import JointRateMapper
from exucobot_bridge.kinematics.panda_kinematics import READY_Q_RAD, PandaKinematics
from exucobot_bridge.kinematics.stop_budget import JointLimitedStop
from exucobot_bridge.trajectory.limit_profiles import FR3, PANDA

KIN = PandaKinematics()
CHECK = PandaKinematics()  # the judge's own model: its updates do not touch the budget's
DAMPING = 1e-3
TICK_S = 1e-3


def _judged_joint_acceleration(q: np.ndarray, v: np.ndarray, x: np.ndarray) -> np.ndarray:
    """What the mock Panda computes for a command going from v to v + x·dt: its joint rates
    dq = J⁺ [v; 0] at q and at the configuration one tick on, differenced (rad/s²)."""
    CHECK.update(q)
    dq0 = CHECK.joint_velocity_for(np.concatenate([v, np.zeros(3)]), DAMPING)
    CHECK.update(q + dq0 * TICK_S)
    dq1 = CHECK.joint_velocity_for(np.concatenate([v + x * TICK_S, np.zeros(3)]), DAMPING)
    return np.asarray((dq1 - dq0) / TICK_S)


def _shares(v: np.ndarray) -> np.ndarray:
    raw = np.maximum(np.abs(v) / np.linalg.norm(v), 1e-3)
    return np.asarray(raw / np.linalg.norm(raw))


@settings(max_examples=40, deadline=None)
@given(offsets=st.lists(st.floats(-0.3, 0.3), min_size=7, max_size=7),
       velocity=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3).filter(
           lambda v: 0.05 < np.linalg.norm(v) <= 0.5),
       margin=st.sampled_from([0.9, 1.0]))
def test_no_split_of_the_budget_moves_a_joint_beyond_the_margin(offsets, velocity,
                                                                margin) -> None:
    q = READY_Q_RAD + np.asarray(offsets)
    v = np.asarray(velocity)
    shares = _shares(v)
    budget = JointLimitedStop(KIN, PANDA, margin).acceleration_m_s2(q, v, shares)
    limit = margin * np.asarray(PANDA.joints.ddq_max_rad_s2)
    worst = 0.0
    for signs in itertools.product((-1.0, 1.0), repeat=3):  # |R_i·x| is largest at a corner
        ddq = _judged_joint_acceleration(q, v, budget * shares * np.asarray(signs))
        worst = max(worst, float(np.max(np.abs(ddq) / limit)))
    # the finite differences of one tick: the configuration moves by dq·dt within it
    assert worst <= 1.0 + 1e-2, worst
    if 0.0 < budget < PANDA.translation_acceleration_m_s2:
        assert worst >= 1.0 - 2e-2, f"not tight: the worst joint at {worst:.3f} of its share"


def test_at_rest_along_an_axis_it_is_the_axis_bound_of_the_envelope_times_the_margin() -> None:
    caps = (PANDA.translation_velocity_m_s, PANDA.translation_acceleration_m_s2,
            PANDA.translation_jerk_m_s3)
    axis_bounds = JointRateMapper(PandaKinematics(), PANDA, 1.0, caps, DAMPING).update(
        READY_Q_RAD, np.zeros(3)).axis_acceleration_m_s2
    stop = JointLimitedStop(KIN, PANDA, 0.9)
    for k in range(3):
        direction = np.zeros(3)
        direction[k] = 1.0
        shares = _shares(direction)
        budget = stop.acceleration_m_s2(READY_Q_RAD, np.zeros(3), shares)
        # the two other axes keep a 1e-3 share each (and the axis' own share is 1 − 1e-6):
        # within 1 % of the pure axis bound
        assert budget == pytest.approx(0.9 * axis_bounds[k], rel=1e-2), (k, budget)


def test_the_moving_configuration_takes_its_share_of_the_joint_limits() -> None:
    stop = JointLimitedStop(KIN, PANDA, 0.9)
    v = np.array([0.5, 0.0, 0.0])
    moving = stop.acceleration_m_s2(READY_Q_RAD, v, _shares(v))
    at_rest = stop.acceleration_m_s2(READY_Q_RAD, np.zeros(3), _shares(v))
    assert moving < at_rest
    assert stop.acceleration_m_s2(READY_Q_RAD, v * 40.0, _shares(v)) == 0.0


def test_the_budget_is_capped_by_the_cartesian_limit() -> None:
    generous = JointLimitedStop(KIN, FR3, 1.0)
    slow = np.array([0.0, 0.01, 0.0])
    assert generous.acceleration_m_s2(READY_Q_RAD, slow, _shares(slow)) \
        <= FR3.translation_acceleration_m_s2


@pytest.mark.parametrize("margin", [0.0, -0.1, 1.5, float("nan")])
def test_a_margin_outside_0_1_is_refused_by_name(margin) -> None:
    with pytest.raises(ConfigError, match="stop joint margin must be in"):
        JointLimitedStop(KIN, PANDA, margin)
