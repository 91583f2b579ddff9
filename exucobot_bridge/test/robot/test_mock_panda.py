"""MockPanda behaves like the robot: tracking with lag, Franka reflex errors, the wrench model."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.kinematics.panda_kinematics import READY_Q_RAD, PandaKinematics
from exucobot_bridge.robot.backend import (
    MODE_IDLE,
    MODE_MOVE,
    MODE_REFLEX,
    RobotError,
    RobotStateError,
)
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.robot.static_offsets import (
    THESIS_OFFSETS_WRENCH,
    THESIS_POSES_Q_RAD,
    StaticOffsetModel,
)
from exucobot_bridge.trajectory.limit_profiles import PANDA

DT = 1e-3
QUIET = {"force_noise_std_n": 0.0, "torque_noise_std_nm": 0.0, "static_offset_scale": 0.0}


def smooth_ramp(k: int, ticks: int) -> float:
    """0 -> 1 over `ticks` with zero slope at both ends (cosine), 1 afterwards."""
    return 0.5 - 0.5 * math.cos(math.pi * min(k, ticks) / ticks)


def drive(mock: MockPanda, peak: np.ndarray, ramp_ticks: int, hold_ticks: int) -> list:
    """Smoothly ramp the command to `peak` and hold it; returns the states."""
    return [mock.step(peak * smooth_ramp(k, ramp_ticks)) for k in range(ramp_ticks + hold_ticks)]


def judging_limits(**cartesian: float) -> object:
    return dataclasses.replace(PANDA, **cartesian)


def joint_limits(**joints: tuple[float, ...]) -> object:
    return dataclasses.replace(PANDA, joints=dataclasses.replace(PANDA.joints, **joints))


# --- start and clock -----------------------------------------------------------------------------


def test_mock_starts_at_franka_ready_pose_with_the_knob_60_mm_below_the_flange() -> None:
    state = MockPanda(MockPandaConfig(start_time_ns=5_000)).start()
    assert np.allclose(state.q_rad, READY_Q_RAD)
    assert state.position_base_m == pytest.approx([0.3069, 0.0, 0.5903 - 0.060], abs=1e-4)
    assert state.time_ns == 5_000
    assert state.robot_mode == MODE_MOVE
    assert state.error is None
    assert state.control_command_success_rate == 1.0


def test_each_step_advances_the_robot_clock_by_exactly_one_millisecond() -> None:
    mock = MockPanda()
    start = mock.start().time_ns
    times = [mock.step(np.zeros(6)).time_ns for _ in range(5)]
    assert times == [start + 1_000_000 * (i + 1) for i in range(5)]


def test_step_before_start_is_refused() -> None:
    with pytest.raises(RobotStateError, match=r"call start\(\) first"):
        MockPanda().step(np.zeros(6))


# --- tracking ------------------------------------------------------------------------------------


@pytest.mark.parametrize("lag_s", [0.0, 0.010, 0.015, 0.020])
def test_measured_position_lags_the_commanded_one_by_the_velocity_lag(lag_s: float) -> None:
    mock = MockPanda(MockPandaConfig(velocity_lag_s=lag_s, **QUIET))
    start = mock.start().position_base_m
    peak = np.array([0.1, -0.05, 0.05, 0.0, 0.0, 0.0])
    states = drive(mock, peak, ramp_ticks=300, hold_ticks=300)
    commanded = sum(peak * smooth_ramp(k, 300) for k in range(600)) * DT
    lag = commanded[:3] - (states[-1].position_base_m - start)
    # discrete first-order lag at constant velocity: v dt (1 - α) / α ≈ v (τ - dt / 2)
    alpha = 1.0 if lag_s == 0.0 else 1.0 - math.exp(-DT / lag_s)
    expected = peak[:3] * DT * (1.0 - alpha) / alpha
    assert np.allclose(lag, expected, atol=2e-5 + 0.02 * np.abs(expected).max())
    # measured EE velocity has reached the command
    velocity = (states[-1].position_base_m - states[-2].position_base_m) / DT
    assert np.allclose(velocity, peak[:3], atol=1e-3)


def test_the_commanded_joints_lead_the_measured_ones_while_moving_and_meet_them_at_rest(
        ) -> None:
    """`q_d_rad` is the configuration the mock resolves each command at (libfranka's q_d):
    ahead of the measured joints by the velocity lag while moving, the same once at rest."""
    mock = MockPanda(MockPandaConfig(**QUIET))
    kin = PandaKinematics(mock.config.ee_offset_m)
    start = mock.start()
    assert start.q_d_rad is not None and np.array_equal(start.q_d_rad, start.q_rad)
    moving = drive(mock, np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]), ramp_ticks=100,
                   hold_ticks=200)[-1]
    assert moving.q_d_rad is not None
    kin.update(moving.q_d_rad)
    lead = kin.ee_pose()[0] - moving.position_base_m
    assert lead[0] == pytest.approx(0.1 * mock.config.velocity_lag_s, rel=0.1), lead
    rest = mock.finish()
    assert rest.q_d_rad is not None
    assert np.allclose(rest.q_d_rad, rest.q_rad, atol=1e-6)


def test_after_finish_the_robot_stands_where_the_commands_took_it() -> None:
    mock = MockPanda(MockPandaConfig(**QUIET))
    start = mock.start().position_base_m
    peak = np.array([0.0, 0.15, -0.05, 0.0, 0.0, 0.2])
    drive(mock, peak, ramp_ticks=400, hold_ticks=200)
    final = mock.finish()
    assert final.robot_mode == MODE_IDLE
    assert np.max(np.abs(final.dq_rad_s)) < 1e-6
    # ramp 400 ticks (mean 1/2) + hold 200 ticks + the stop ramp: 0.4 s worth at the peak and more
    travelled = final.position_base_m - start
    assert travelled[1] / peak[1] == pytest.approx(travelled[2] / peak[2], rel=1e-3)
    assert 0.4 < travelled[1] / peak[1] < 0.5


def test_commanded_rotation_turns_the_ee_about_the_base_axis() -> None:
    mock = MockPanda(MockPandaConfig(**QUIET))
    q0 = mock.start().orientation_base_xyzw
    peak = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.3])
    drive(mock, peak, ramp_ticks=200, hold_ticks=300)
    final = mock.finish()
    kin = PandaKinematics()
    kin.update(READY_Q_RAD)
    _, r0 = kin.ee_pose()
    kin.update(final.q_rad)
    _, r1 = kin.ee_pose()
    delta = r1 @ r0.T  # base-frame rotation: about z only
    angle = math.atan2(delta[1, 0], delta[0, 0])
    assert delta[2, 2] == pytest.approx(1.0, abs=1e-6)
    assert angle > 0.1
    assert np.linalg.norm(q0) == pytest.approx(1.0)


def test_null_space_pull_returns_the_elbow_home_without_moving_the_ee() -> None:
    # first move the elbow away along the self-motion of the ready EE pose (pull toward q3 = 0.5)
    away = READY_Q_RAD + np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0])
    mock = MockPanda(MockPandaConfig(q_home_rad=tuple(away), nullspace_gain_1_s=3.0, **QUIET))
    start = mock.start()
    for _ in range(3000):
        mock.step(np.zeros(6))
    q_moved = mock.finish().q_rad
    gap_before = np.linalg.norm(q_moved - READY_Q_RAD)
    assert gap_before > 0.1
    # then let the default home posture pull it back
    mock = MockPanda(MockPandaConfig(q_start_rad=tuple(q_moved), nullspace_gain_1_s=3.0, **QUIET))
    mock.start()
    for _ in range(3000):
        state = mock.step(np.zeros(6))
    assert np.linalg.norm(state.q_rad - READY_Q_RAD) < 0.1 * gap_before
    assert np.linalg.norm(state.position_base_m - start.position_base_m) < 2e-4


# --- reflex errors -------------------------------------------------------------------------------


def run_until_error(mock: MockPanda, commands) -> RobotError:
    mock.start()
    with pytest.raises(RobotError) as info:
        for twist in commands:
            mock.step(twist)
    return info.value


def ramp_commands(peak: np.ndarray, ticks: int = 2000):
    return (peak * smooth_ramp(k, ticks) for k in range(ticks))


@pytest.mark.parametrize(
    ("name", "config", "commands"),
    [
        (
            "cartesian_motion_generator_velocity_limits_violation",
            {"limits": judging_limits(translation_velocity_m_s=0.05)},
            ramp_commands(np.array([0.1, 0, 0, 0, 0, 0])),
        ),
        (
            "cartesian_motion_generator_velocity_limits_violation",
            {"limits": judging_limits(rotation_velocity_rad_s=0.1)},
            ramp_commands(np.array([0, 0, 0, 0.2, 0, 0])),
        ),
        (
            "cartesian_motion_generator_velocity_discontinuity",  # 20 m/s² > 13
            {},
            [np.zeros(6), np.array([0.02, 0, 0, 0, 0, 0])],
        ),
        (
            "cartesian_motion_generator_acceleration_discontinuity",  # 10 m/s² ok, 10⁴ m/s³ > 6500
            {},
            [np.zeros(6), np.array([0, 0.01, 0, 0, 0, 0])],
        ),
        (
            "cartesian_motion_generator_acceleration_discontinuity",  # 20 rad/s² ok, jerk > 12500
            {},
            [np.array([0, 0, 0, 0, 0, 0.02])],
        ),
        (
            "cartesian_motion_generator_joint_velocity_limits_violation",
            {"limits": joint_limits(dq_max_rad_s=(0.1,) * 7)},
            ramp_commands(np.array([0.1, 0, 0, 0, 0, 0])),
        ),
        (
            "cartesian_motion_generator_joint_velocity_discontinuity",
            {"limits": joint_limits(ddq_max_rad_s2=(0.5,) * 7)},
            ramp_commands(np.array([0.1, 0, 0, 0, 0, 0]), ticks=200),
        ),
        (
            "cartesian_motion_generator_joint_acceleration_discontinuity",
            {"limits": joint_limits(dddq_max_rad_s3=(50.0,) * 7)},
            [np.zeros(6), np.array([0.001, 0, 0, 0, 0, 0])],
        ),
    ],
)
def test_a_command_breaking_a_limit_raises_that_franka_error(name, config, commands) -> None:
    mock = MockPanda(MockPandaConfig(**config))
    error = run_until_error(mock, commands)
    assert error.error_name == name
    assert error.state is not None
    assert error.state.error == name
    assert error.state.robot_mode == MODE_REFLEX


def test_rotating_joint_7_into_its_limit_raises_a_joint_position_limits_violation() -> None:
    q_start = READY_Q_RAD.copy()
    q_start[6] = PANDA.joints.q_max_rad[6] - 0.02
    mock = MockPanda(MockPandaConfig(q_start_rad=tuple(q_start), **QUIET))
    kin = PandaKinematics()
    kin.update(q_start)
    _, rotation = kin.ee_pose()
    spin = np.concatenate([np.zeros(3), rotation[:, 2] * 0.5])  # about the flange axis
    with pytest.raises(RobotError, match="joint_position_limits_violation"):
        mock.start()
        for twist in ramp_commands(spin, ticks=300):
            mock.step(twist)
    assert mock.state.q_rad[6] <= PANDA.joints.q_max_rad[6]


def test_a_push_above_the_40_newton_collision_threshold_raises_a_cartesian_reflex() -> None:
    mock = MockPanda(MockPandaConfig(**QUIET))
    mock.start()
    mock.set_user_wrench_base(np.array([0.0, 39.0, 0.0, 0.0, 0.0, 0.0]))
    mock.step(np.zeros(6))  # 39 N: below the threshold
    mock.set_user_wrench_base(np.array([0.0, 41.0, 0.0, 0.0, 0.0, 0.0]))
    with pytest.raises(RobotError, match="cartesian_reflex") as info:
        mock.step(np.zeros(6))
    assert info.value.state.wrench_ext_base[1] == pytest.approx(-41.0)


def test_a_torque_above_the_threshold_raises_a_cartesian_reflex() -> None:
    mock = MockPanda(MockPandaConfig(collision_torque_threshold_nm=5.0, **QUIET))
    mock.start()
    mock.set_user_wrench_profile(lambda t_s: np.array([0, 0, 0, 0, 0, 100.0 * t_s]))
    with pytest.raises(RobotError, match="cartesian_reflex"):
        for _ in range(100):
            mock.step(np.zeros(6))
    assert mock.state.time_ns == pytest.approx(51_000_000, abs=1_000_000)  # 100 t > 5 at 50 ms


def test_a_non_finite_command_stops_the_motion() -> None:
    mock = MockPanda()
    mock.start()
    with pytest.raises(RobotError, match="not finite"):
        mock.step(np.array([np.nan, 0, 0, 0, 0, 0]))
    assert mock.state.robot_mode == MODE_REFLEX


def test_a_twist_of_the_wrong_shape_is_a_programming_error_that_leaves_the_motion_running() -> None:
    mock = MockPanda()
    mock.start()
    with pytest.raises(ValueError, match=r"shape \(6,\)"):
        mock.step(np.zeros(3))
    assert mock.state.robot_mode == MODE_MOVE


def test_after_an_error_commands_are_ignored_until_recover() -> None:
    mock = MockPanda(MockPandaConfig(**QUIET))
    mock.start()
    drive(mock, np.array([0.1, 0, 0, 0, 0, 0]), ramp_ticks=200, hold_ticks=50)
    with pytest.raises(RobotError, match="velocity_discontinuity"):
        mock.step(np.array([0.5, 0, 0, 0, 0, 0]))
    states = [mock.step(np.array([0.1, 0, 0, 0, 0, 0])) for _ in range(300)]
    assert all(s.error == "cartesian_motion_generator_velocity_discontinuity" for s in states)
    assert all(s.robot_mode == MODE_REFLEX for s in states)
    assert np.max(np.abs(states[-1].dq_rad_s)) < 1e-6  # braked to rest, command ignored
    assert np.linalg.norm(states[-1].position_base_m - states[-100].position_base_m) < 1e-6
    with pytest.raises(RobotStateError, match=r"recover\(\)"):
        mock.start()
    recovered = mock.recover()
    assert recovered.error is None
    assert recovered.robot_mode == MODE_IDLE
    before = mock.start().position_base_m
    drive(mock, np.array([0.1, 0, 0, 0, 0, 0]), ramp_ticks=200, hold_ticks=50)
    assert mock.state.position_base_m[0] > before[0] + 0.01


# --- wrench --------------------------------------------------------------------------------------


def test_reported_wrench_is_minus_the_user_push_in_the_base_frame() -> None:
    mock = MockPanda(MockPandaConfig(**QUIET))
    mock.start()
    push = np.array([5.0, -3.0, 2.0, 0.1, -0.2, 0.3])
    mock.set_user_wrench_base(push)
    state = mock.step(np.zeros(6))
    assert np.allclose(state.wrench_ext_base, -push, atol=1e-12)


def test_scripted_push_profile_is_evaluated_at_robot_time() -> None:
    mock = MockPanda(MockPandaConfig(**QUIET))
    mock.start()
    mock.set_user_wrench_profile(lambda t_s: np.array([5.0 if t_s <= 0.3 else 0.0, 0, 0, 0, 0, 0]))
    forces = [mock.step(np.zeros(6)).wrench_ext_base[0] for _ in range(400)]
    assert forces[299] == -5.0  # t = 0.300 s
    assert forces[300] == 0.0  # t = 0.301 s


def test_static_offsets_reproduce_thesis_table_3_1_at_the_table_3_2_poses() -> None:
    model = StaticOffsetModel()
    for q, expected in zip(THESIS_POSES_Q_RAD, THESIS_OFFSETS_WRENCH, strict=True):
        assert np.allclose(model.offset(q), expected, atol=1e-12)
    far = np.array([2.0, -1.5, 2.0, -0.5, 2.0, 0.2, 2.5])
    assert np.allclose(model.offset(far), THESIS_OFFSETS_WRENCH.mean(axis=0), atol=1e-3)


def test_static_offsets_stay_of_the_measured_size_across_the_workspace() -> None:
    model = StaticOffsetModel()
    rng = np.random.default_rng(1)
    q_min, q_max = np.array(PANDA.joints.q_min_rad), np.array(PANDA.joints.q_max_rad)
    offsets = np.array([model.offset(rng.uniform(q_min, q_max)) for _ in range(2000)])
    assert np.max(np.abs(offsets[:, :3])) < 3.0  # N; the table's largest is 1.646
    assert np.max(np.abs(offsets[:, 3:])) < 1.0  # N·m; the table's largest is 0.628


def test_untouched_robot_reports_the_offset_of_its_pose_plus_noise_of_the_thesis_size() -> None:
    pose_3 = THESIS_POSES_Q_RAD[2]
    mock = MockPanda(MockPandaConfig(q_start_rad=tuple(pose_3), q_home_rad=tuple(pose_3), seed=7))
    mock.start()
    wrenches = np.array([mock.step(np.zeros(6)).wrench_ext_base for _ in range(3000)])
    assert np.max(np.abs(mock.state.q_rad - pose_3)) < 1e-6
    n = len(wrenches)
    sigma = np.array([0.02] * 3 + [0.003] * 3)
    assert np.all(
        np.abs(wrenches.mean(axis=0) - THESIS_OFFSETS_WRENCH[2]) < 4 * sigma / math.sqrt(n)
    )
    assert np.allclose(wrenches.std(axis=0), sigma, rtol=0.08)


def test_accelerating_the_ee_mass_adds_its_inertial_reaction_m_times_a() -> None:
    mass = 2.0
    mock = MockPanda(MockPandaConfig(mass_kg=mass, **QUIET))
    mock.start()
    accel = 2.0  # m/s², constant after a smooth jerk-in
    ticks, jerk_in = 200, 50
    speed, states = 0.0, []
    for k in range(ticks):
        speed += accel * smooth_ramp(k, jerk_in) * DT
        states.append(mock.step(np.array([speed, 0, 0, 0, 0, 0])))
    # the robot pushes the mass forward: the compensating effort points along the acceleration
    assert states[-1].wrench_ext_base[0] == pytest.approx(mass * accel, rel=0.03)
    assert abs(states[-1].wrench_ext_base[1]) < 0.05 * mass * accel


# --- determinism and config ----------------------------------------------------------------------


def test_same_seed_and_commands_give_identical_states() -> None:
    def run(seed: int) -> np.ndarray:
        mock = MockPanda(MockPandaConfig(seed=seed))
        mock.start()
        states = drive(mock, np.array([0.05, 0.02, 0, 0, 0, 0.1]), ramp_ticks=100, hold_ticks=100)
        return np.array([np.concatenate([s.q_rad, s.wrench_ext_base]) for s in states])

    assert np.array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("velocity_lag_s", -0.01),
        ("mass_kg", float("nan")),
        ("force_noise_std_n", -1.0),
        ("collision_force_threshold_n", 0.0),
        ("ee_offset_m", 2.0),
        ("q_start_rad", (0.0,) * 7),  # joint 4 must be negative
        ("q_home_rad", (0.0,) * 6),
        ("seed", 1.5),
        ("start_time_ns", -1),
    ],
)
def test_config_rejects_a_bad_value_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ConfigError, match=field):
        MockPandaConfig(**{field: value})


@settings(max_examples=8, deadline=None)
@given(
    st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
    st.floats(0.5, 2.0),
    st.integers(0, 2**31),
)
def test_smooth_commands_within_the_limits_never_trip_an_error(amplitude, frequency_hz, seed):
    # up to 0.15 m/s and 0.3 rad/s, sinusoidal at 0.5-2 Hz, faded in: inside every limit, the
    # joints' too (at 2.75 Hz, 0.087 m/s along x with 0.17 rad/s about y asked joint 2 for
    # 7.59 rad/s², 1.01x its limit: the mock rightly tripped, as the robot would)
    scale = np.array([0.15] * 3 + [0.3] * 3) / math.sqrt(3.0)
    peak = np.asarray(amplitude) * scale
    mock = MockPanda(MockPandaConfig(seed=seed))
    mock.start()
    for k in range(800):
        phase = 2.0 * math.pi * frequency_hz * k * DT
        state = mock.step(peak * smooth_ramp(k, 200) * math.sin(phase))
    assert state.error is None
    assert mock.finish().robot_mode == MODE_IDLE


# --- missed periods: the clock is a quartz ----------------------------------------------------


def test_missed_periods_advance_the_clock_by_the_elapsed_time_and_lower_the_success_rate() -> None:
    mock = MockPanda(MockPandaConfig(**QUIET))
    start = mock.start().time_ns
    twist = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0])
    drive(mock, twist, 200, 0)
    before = mock.state
    state = mock.miss_periods(10)
    assert state.time_ns == start + 210 * 1_000_000
    assert state.control_command_success_rate == pytest.approx(0.90)  # 10 of the last 100
    assert mock.missed_periods == 10
    # the held twist kept the end effector moving at the last command (10 mm/s) for 10 ms
    moved = state.position_base_m[0] - before.position_base_m[0]
    assert moved == pytest.approx(0.01 * 0.010, rel=0.05)
    for _ in range(100):  # the misses leave the window of the last 100 periods
        state = mock.step(twist)
    assert state.control_command_success_rate == 1.0 and state.error is None


def test_the_command_after_missed_periods_is_judged_against_the_last_received_one() -> None:
    mock = MockPanda(MockPandaConfig(**QUIET))
    mock.start()
    peak = np.array([0.05, 0.0, 0.03, 0.0, 0.0, 0.0])
    drive(mock, peak, 300, 0)  # still accelerating at the end
    mock.miss_periods(120)  # a 120 ms stall of the loop
    continued = [mock.step(peak * smooth_ramp(k, 300)) for k in range(300, 400)]
    assert all(s.error is None for s in continued)


def test_more_consecutive_misses_than_the_limit_stop_with_communication_constraints_violation(
) -> None:
    mock = MockPanda(MockPandaConfig(max_consecutive_misses=20, **QUIET))
    start = mock.start().time_ns
    mock.step(np.zeros(6))
    mock.miss_periods(20)  # at the limit: still moving
    mock.step(np.zeros(6))  # an arrived command resets the count
    assert mock.state.robot_mode == MODE_MOVE
    with pytest.raises(RobotError, match=r"communication_constraints_violation: 21 consecutive"):
        mock.miss_periods(25)
    state = mock.state
    assert state.robot_mode == MODE_REFLEX and state.error == "communication_constraints_violation"
    assert state.time_ns == start + (1 + 20 + 1 + 21) * 1_000_000
    assert mock.recover().error is None


def test_without_a_limit_a_long_stall_only_costs_success_rate() -> None:
    mock = MockPanda(MockPandaConfig(**QUIET))  # default: max_consecutive_misses 0 = no limit
    mock.start()
    state = mock.miss_periods(500)
    assert state.robot_mode == MODE_MOVE and state.control_command_success_rate == 0.0


def test_an_invalid_miss_limit_is_named() -> None:
    with pytest.raises(ConfigError, match=r"max_consecutive_misses=-1 must be an integer"):
        MockPanda(MockPandaConfig(max_consecutive_misses=-1))
