"""The joint limits mapped at a configuration (the loop's: the commanded one;
kinematics/joint_rate_map.py) and the guard's joint stage (trajectory/limit_guard.py) that
judges every command against them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.kinematics.joint_rate_map import JointRateMap, JointRateMapper
from exucobot_bridge.kinematics.panda_kinematics import READY_Q_RAD, PandaKinematics
from exucobot_bridge.loop.loop_config import READY_POSE_ENVELOPE, LoopConfig, envelope_profile
from exucobot_bridge.trajectory.limit_guard import LimitGuard
from exucobot_bridge.trajectory.limit_profiles import PANDA

MARGIN = 0.9
CAPS = (PANDA.translation_velocity_m_s, PANDA.translation_acceleration_m_s2,
        PANDA.translation_jerk_m_s3)


def mapper() -> JointRateMapper:
    return JointRateMapper(PandaKinematics(0.06, PANDA), PANDA, MARGIN, CAPS)


def configurations(count: int, seed: int = 3) -> list[np.ndarray]:
    """The ready pose and configurations around it (±0.3 rad per joint, within the limits)."""
    rng = np.random.default_rng(seed)
    return [READY_Q_RAD] + [READY_Q_RAD + rng.uniform(-0.3, 0.3, 7) for _ in range(count - 1)]


def test_along_each_axis_the_bound_puts_exactly_one_joint_at_its_room() -> None:
    m = mapper().update(READY_Q_RAD, (0.0, 0.0, 0.0))
    rows = np.asarray(m.rows)
    room = np.asarray(m.acceleration_room_rad_s2)
    for axis in range(3):
        a = np.zeros(3)
        a[axis] = m.axis_acceleration_m_s2[axis]
        use = np.abs(rows @ a) / room
        assert use.max() == pytest.approx(1.0, rel=1e-9), axis
    # the figures at the ready pose (joint limits alone, without the margin): about
    # 2.4 m/s² along x, 5.9 along y, 4.2 along z, 2.3 in the worst direction
    x, y, z = (a / MARGIN for a in m.axis_acceleration_m_s2)
    assert (round(x, 1), round(y, 1), round(z, 1)) == (2.4, 5.9, 4.2)
    assert m.acceleration_m_s2 / MARGIN == pytest.approx(2.3, abs=0.05)
    assert m.acceleration_m_s2 < min(m.axis_acceleration_m_s2)


def test_the_configuration_term_takes_its_share_of_the_acceleration_room() -> None:
    at_rest = mapper().update(READY_Q_RAD, (0.0, 0.0, 0.0))
    moving = mapper().update(READY_Q_RAD, (0.0, 0.0, 0.5))
    assert all(np.asarray(at_rest.row_rates).ravel() == 0.0)
    assert moving.acceleration_m_s2 < at_rest.acceleration_m_s2
    assert moving.velocity_m_s == at_rest.velocity_m_s  # velocity is first order, exact


def _joint_model(m: JointRateMap, twists: np.ndarray, tick_s: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(joint velocities, joint accelerations) as the map models them: w = R v,
    α_k = R a_k + dR/dt v_(k-1)."""
    rows, rates = np.asarray(m.rows), np.asarray(m.row_rates)
    v = np.vstack([np.zeros((1, 3)), twists])
    a = np.diff(v, axis=0) / tick_s
    return v[1:] @ rows.T, a @ rows.T + v[:-1] @ rates.T


@pytest.mark.parametrize("q", configurations(12), ids=lambda q: "")
def test_random_wishes_never_take_a_joint_beyond_its_room(q) -> None:
    """Wishes far beyond every limit, in random directions, for 2 s at a fixed map (the
    configuration term included): every joint velocity and acceleration the commands imply
    stays within margin × its limit, and the jerk norm within the map's bound."""
    m = mapper().update(q, (0.2, -0.1, 0.3))
    guard = LimitGuard(PANDA, 1e-3, 0.95)
    guard.set_joint_map(m, CAPS)
    rng = np.random.default_rng(int(1e6 * q[0]) % 2**32)
    twists = []
    wish = np.zeros(3)
    for k in range(2000):
        if k % 100 == 0:
            wish = rng.normal(size=3) * rng.choice([0.05, 0.5, 5.0])
        guard.limit(*wish)
        guard._joints = (guard._joints[0], 0)  # a fixed map: no extrapolation
        twists.append(guard.command[:3])
    twists_a = np.asarray(twists)
    w, alpha = _joint_model(m, twists_a, 1e-3)
    tol = 1 + 1e-9
    assert np.all(np.abs(w) <= np.asarray(m.velocity_room_rad_s) * tol)
    assert np.all(np.abs(alpha) <= np.asarray(m.acceleration_room_rad_s2) * tol)
    jerk = np.linalg.norm(np.diff(np.diff(np.vstack([np.zeros((2, 3)), twists_a]), axis=0),
                          axis=0), axis=1) / 1e-6
    assert jerk.max() <= min(0.95 * CAPS[2], m.jerk_m_s3) * tol
    assert guard.clamps_joint > 0  # the joints, not the Cartesian norms, bound these wishes
    used = max((np.abs(w) / np.asarray(m.velocity_room_rad_s)).max(),
               (np.abs(alpha) / np.asarray(m.acceleration_room_rad_s2)).max())
    assert used > 0.999  # and it does go up to the room


def test_a_margin_outside_0_1_is_refused_by_name() -> None:
    for margin in (0.0, -0.5, 1.5, math.nan):
        with pytest.raises(ConfigError, match="joint limit margin must be in"):
            JointRateMapper(PandaKinematics(0.06, PANDA), PANDA, margin, CAPS)


def test_the_rows_rate_is_the_derivative_along_the_commanded_joint_motion() -> None:
    """Pinocchio's Jacobian time variation gives dR/dt; a central difference of R along the
    joint velocity R v agrees with it to the difference's own error."""
    kin = PandaKinematics(0.06, PANDA)
    v = np.array([0.2, -0.3, 0.1])
    for q in configurations(5):
        rows, rates = kin.translation_rows_and_rates(q, v, 1e-3)
        h = 1e-5
        kin.update(q + rows @ v * h)
        ahead = kin.damped_pinv(1e-3)[:, :3]
        kin.update(q - rows @ v * h)
        behind = kin.damped_pinv(1e-3)[:, :3]
        assert np.allclose(rates, (ahead - behind) / (2 * h), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize(("overrides", "message"), [
    ({"joint_limit_margin": 1.5}, r"joint_limit_margin=1.5 must be in \[0, 1\]"),
    ({"joint_limit_margin": math.nan}, r"joint_limit_margin=nan must be in \[0, 1\]"),
    ({"joint_map_ticks": 0}, r"joint_map_ticks=0 must be an integer >= 1"),
    ({"joint_map_ticks_near_limits": 0.5}, r"joint_map_ticks_near_limits=0.5 must be an integer"),
    ({"envelope_velocity_m_s": -1.0}, r"envelope_velocity_m_s=-1.0 must be a positive number"),
    ({"envelope_jerk_m_s3": math.nan}, r"envelope_jerk_m_s3=nan must be a positive number"),
    ({"joint_limit_margin": 0.0},
     r"joint_limit_margin=0 plays within the envelope_\* box alone, but envelope_velocity_m_s, "
     r"envelope_acceleration_m_s2, envelope_jerk_m_s3 is unbounded"),
    ({"joint_limit_margin": 0.0, "envelope_velocity_m_s": 0.5, "envelope_jerk_m_s3": 750.0},
     r"but envelope_acceleration_m_s2 is unbounded"),
])
def test_bad_limit_settings_are_refused_by_name(overrides, message) -> None:
    with pytest.raises(ConfigError, match=message):
        LoopConfig(**overrides)


def test_the_fixed_box_is_still_there_for_who_asks_for_it() -> None:
    config = LoopConfig(joint_limit_margin=0.0, **READY_POSE_ENVELOPE)
    envelope = envelope_profile(config)
    assert (envelope.translation_velocity_m_s, envelope.translation_acceleration_m_s2,
            envelope.translation_jerk_m_s3) == (0.5, 1.5, 750.0)
    assert envelope_profile(LoopConfig()) == PANDA  # by default no caps: the joint map binds


def test_towards_a_position_limit_a_joint_may_move_only_as_fast_as_it_still_stops_before_it(
        ) -> None:
    """Joint 2 at its lower limit's doorstep: its room towards the limit is the stopping
    speed (v·τ + v²/(2a) = distance to the buffer, τ the map's 10 ms, a half its acceleration
    room), the room away from it stays the velocity room; 0 inside the buffer."""
    from exucobot_bridge.kinematics.joint_rate_map import POSITION_BRAKE_SHARE, POSITION_BUFFER_RAD
    joints = PANDA.joints
    room_v, room_a = MARGIN * joints.dq_max_rad_s[1], MARGIN * joints.ddq_max_rad_s2[1]
    for distance in (0.001, 0.01, 0.1):
        q = np.array(READY_Q_RAD, dtype=float)
        q[1] = joints.q_min_rad[1] + POSITION_BUFFER_RAD + distance
        m = mapper().update(q, (0.0, 0.0, 0.0))
        v = m.velocity_room_down_rad_s[1]
        a, tau = POSITION_BRAKE_SHARE * room_a, 0.01
        assert v * tau + v * v / (2 * a) == pytest.approx(distance, rel=1e-9)
        assert m.velocity_room_up_rad_s[1] == room_v and m.near_position_limits
    q[1] = joints.q_min_rad[1] + 0.5 * POSITION_BUFFER_RAD
    assert mapper().update(q, (0.0, 0.0, 0.0)).velocity_room_down_rad_s[1] == 0.0
    at_ready = mapper().update(READY_Q_RAD, (0.0, 0.0, 0.0))
    assert not at_ready.near_position_limits
    assert at_ready.velocity_room_up_rad_s == at_ready.velocity_room_rad_s


def test_the_guard_holds_a_joint_within_its_room_towards_a_position_limit() -> None:
    """A wish that drives joint 2 towards its limit is clamped to the joint's stopping speed,
    while the same wish at the ready pose is not."""
    q = np.array(READY_Q_RAD, dtype=float)
    q[1] = PANDA.joints.q_min_rad[1] + 0.03
    m = mapper().update(q, (0.0, 0.0, 0.0))
    row = np.asarray(m.rows[1])
    wish = -row * 1.0 / (row @ row)  # joint 2 at -1 rad/s, towards q_min: beyond its room
    guard = LimitGuard(PANDA)
    guard.set_joint_map(m, CAPS)
    for _ in range(300):
        guard.limit(*wish)
        assert row @ np.asarray(guard.command[:3]) >= -m.velocity_room_down_rad_s[1] - 1e-9
    assert m.velocity_room_down_rad_s[1] < 0.5  # the wish asks for twice that and more
    assert row @ np.asarray(guard.command[:3]) < -0.9 * m.velocity_room_down_rad_s[1]


def test_the_stretched_elbow_is_where_the_reach_ends_and_joint_4_is_kept_from_it() -> None:
    """The angle from the model's joint placements is where the wrist is farthest from joint
    2 and the Jacobian (all 6 rows: commands keep the orientation) loses rank; joint 4's room
    towards it is the stopping speed to ELBOW_STRETCH_MARGIN_RAD short of it, from whichever
    side it is on."""
    from exucobot_bridge.kinematics.joint_rate_map import ELBOW_STRETCH_MARGIN_RAD
    kin = PandaKinematics(0.06, PANDA)
    stretched = kin.elbow_stretched_q4_rad
    assert stretched == pytest.approx(-(math.atan(0.0825 / 0.316) + math.atan(0.0825 / 0.384)),
                                      abs=1e-12)  # the Panda's link offsets (its DH table)
    smallest = []
    for q4 in (stretched - 0.1, stretched, stretched + 0.1):
        q = np.array(READY_Q_RAD, dtype=float)
        q[3] = q4
        kin.update(q)
        smallest.append(np.linalg.svd(kin.jacobian(), compute_uv=False)[-1])
    assert smallest[1] < 1e-3 < 0.01 < min(smallest[0], smallest[2])
    room_v = MARGIN * PANDA.joints.dq_max_rad_s[3]
    for side in (-1.0, 1.0):
        q = np.array(READY_Q_RAD, dtype=float)
        q[3] = stretched + side * (ELBOW_STRETCH_MARGIN_RAD + 0.05)
        m = mapper().update(q, (0.0, 0.0, 0.0))
        towards, away = ((m.velocity_room_up_rad_s[3], m.velocity_room_down_rad_s[3])
                         if side < 0 else
                         (m.velocity_room_down_rad_s[3], m.velocity_room_up_rad_s[3]))
        assert 0.0 < towards < 0.5 * room_v and m.near_position_limits
        if side < 0:  # (beyond the stretch, joint 4's upper end is 0.08 rad further on)
            assert away == room_v
        q[3] = stretched + side * 0.5 * ELBOW_STRETCH_MARGIN_RAD  # inside the margin: no way on
        m = mapper().update(q, (0.0, 0.0, 0.0))
        assert (m.velocity_room_up_rad_s[3] if side < 0 else m.velocity_room_down_rad_s[3]) == 0.0


def test_the_robots_own_null_space_motion_is_measured_and_a_lagging_end_effector_is_not() -> None:
    """What the commanded joints do beyond R v is the map's offset, but only its part that
    moves no end effector (the robot's null-space motion, as the mock's pull towards its home
    configuration); a part along the task (the robot not yet following, as franky-sim, whose
    commanded joints are its measured ones) is left out. The offset's change between two maps
    is its rate; a map without a joint velocity has neither, nor has the next."""
    kin = PandaKinematics(0.06, PANDA)
    q = np.array(READY_Q_RAD, dtype=float) + 0.1
    kin.update(q)
    jac, pinv = kin.jacobian(), kin.damped_pinv(1e-3)
    rng = np.random.default_rng(5)
    y = rng.normal(size=7)
    null = y - pinv @ (jac @ y)  # moves no end effector
    lag = pinv @ np.array([0.02, -0.01, 0.03, 0.0, 0.0, 0.0])  # moves it
    v = np.array([0.1, -0.05, 0.02])
    m0 = JointRateMapper(kin, PANDA, MARGIN, CAPS)
    rows = np.asarray(m0.update(q, v).rows)
    assert m0.update(q, v).offset_velocity_rad_s == (0.0,) * 7
    first = m0.update(q, v, rows @ v + 0.1 * null + lag, time_ns=10_000_000)
    np.testing.assert_allclose(first.offset_velocity_rad_s, 0.1 * null, atol=1e-5)  # damping
    assert first.offset_rate_rad_s2 == (0.0,) * 7  # nothing to take a rate from yet
    second = m0.update(q, v, rows @ v + 0.3 * null, time_ns=20_000_000)
    np.testing.assert_allclose(second.offset_rate_rad_s2, 0.2 * null / 0.01, atol=1e-3)
    assert m0.update(q, v).offset_rate_rad_s2 == (0.0,) * 7
    after_gap = m0.update(q, v, rows @ v + 0.3 * null, time_ns=30_000_000)
    assert after_gap.offset_rate_rad_s2 == (0.0,) * 7  # the map before had none


def test_the_guard_counts_the_robots_offset_into_a_joints_velocity() -> None:
    """A joint the robot's own motion already drives at 0.95 of its room leaves a wish that
    adds to it only what is left, and one that takes from it its whole room."""
    from dataclasses import replace
    q = np.array(READY_Q_RAD, dtype=float)
    plain = mapper().update(q, (0.0, 0.0, 0.0))
    row = np.asarray(plain.rows[0])
    room = plain.velocity_room_up_rad_s[0]
    offset = [0.0] * 7
    offset[0] = 0.95 * room
    pushed = replace(plain, offset_velocity_rad_s=tuple(offset))
    wish = row * (0.3 * room) / (row @ row)  # joint 1 at 0.3 of its room, same direction
    for joint_map, limited in ((plain, False), (pushed, True)):
        guard = LimitGuard(PANDA)
        guard.set_joint_map(joint_map, CAPS)
        for _ in range(400):
            guard.limit(*wish)
        w = row @ np.asarray(guard.command[:3])
        if limited:
            assert w + offset[0] <= room + 1e-9 and w > 0.03 * room
        else:
            assert w == pytest.approx(0.3 * room, rel=1e-6)
    guard = LimitGuard(PANDA)
    guard.set_joint_map(pushed, CAPS)
    for _ in range(400):
        guard.limit(*-wish)  # against it: nothing in the way
    assert row @ np.asarray(guard.command[:3]) == pytest.approx(-0.3 * room, rel=1e-6)


def test_when_no_command_keeps_every_room_an_acceleration_limit_is_the_last_to_give_way() -> None:
    """Joint A runs at 0.5 rad/s towards a position limit its room allows 0.1 for, while the
    configuration term drives joint B at 0.95 of its acceleration room: braking A would take
    B beyond its acceleration limit, which the robot refuses, while a velocity room towards a
    position limit is a stopping speed with a buffer behind it. The guard's least bad command
    keeps B's acceleration (the previous one, 0) rather than the one with the smallest excess
    over any room (A braking, B at 1.7 of its room)."""
    from exucobot_bridge.trajectory.limit_guard import _joint_stage
    V, A, J = 1.7, 13.0, 750.0
    a_row = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 10.0, 100.0, 1.0 / J)
    b_row = (1.0, 0.0, 0.0, -1.9, 0.0, 0.0, 0.0, 0.0, 10.0, 10.0, 1.0, 1.0 / J)
    wish = (-50.0, 0.0, 0.0)  # brake A as hard as the Cartesian limit allows
    chosen = _joint_stage((a_row, b_row), 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, *wish, 1e-3,
                          (V, A, J))
    assert chosen is not None
    alpha_b = chosen[0] - 0.95
    assert abs(alpha_b) <= 1.0, chosen  # within B's acceleration room
