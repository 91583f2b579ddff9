"""A reference that leads a joint to the end of its range, in robot time: the real control
loop and mock Panda (which judges the joint positions as the robot does), tick by tick.

Drawn back along -x at 0.2 m/s from the ready pose, the arm folds until joint 2 reaches its
lower limit (-1.7628 rad) after about 1.8 s. Before the guard knew the joints' positions the
robot stopped there with `cartesian_motion_generator_joint_position_limits_violation`; the
joint map's velocity rooms now shrink towards each end of a range (the stopping speed,
kinematics/joint_rate_map.py), and the map is rebuilt every `joint_map_ticks_near_limits` ticks
there: the joint comes to rest POSITION_BUFFER_RAD short of its limit, and the end effector
follows the reference as far as the other joints allow.

Sent straight up or along +x instead, the arm stretches: near the stretched elbow the joint
rates of a translation grow without bound, and the robot stopped with a joint acceleration
error of joint 4 after about 320 mm up or 400 mm along x. Joint 4 is now kept
ELBOW_STRETCH_MARGIN_RAD from the stretch like a position limit, and comes to rest there.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from exucobot_bridge.kinematics.joint_rate_map import ELBOW_STRETCH_MARGIN_RAD, POSITION_BUFFER_RAD
from exucobot_bridge.kinematics.panda_kinematics import PandaKinematics
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerConfig

SPEED_M_S, RAMP_S, DURATION_S = 0.2, 0.5, 2.5


def drive(direction: np.ndarray, duration_s: float, joint: int, end_rad: float,
          after_ticks: int = 1000) -> tuple[float, np.ndarray]:
    """Send the reference along `direction` for `duration_s`, `after_ticks` more ticks after
    it (the playout, the hold and the stop); assert no robot error on every tick. Returns
    the closest `joint` came to `end_rad` (signed: > 0 short of it) and how far the end
    effector moved (m, base)."""
    config = LoopConfig(backend="mock", realtime=False, streamer=StreamerConfig(target_fill=4),
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    p0 = loop.state.position_base_m.copy()
    side = 1.0 if end_rad > loop.state.q_rad[joint] else -1.0
    closest, sequence = math.inf, 0
    ticks = round(duration_s * 1000)
    for tick in range(ticks + after_ticks):
        if tick % 5 == 0 and tick < ticks:  # a 200 Hz reference: a cosine ramp, then cruise
            t = (tick + 5) * 1e-3
            if t < RAMP_S:
                s = SPEED_M_S * (t - RAMP_S / math.pi * math.sin(math.pi * t / RAMP_S)) / 2
                v = SPEED_M_S * (1.0 - math.cos(math.pi * t / RAMP_S)) / 2
            else:
                s, v = SPEED_M_S * (RAMP_S / 2 + t - RAMP_S), SPEED_M_S
            sequence += 1
            channels.ring.push(ReferenceSample.from_arrays(
                sequence, t, 0.005, 0, p0 + direction * s, direction * v, np.zeros(3)))
        loop.tick()
        assert loop.state.error is None, channels.read_text()["last_error"]
        closest = min(closest, side * float(end_rad - loop.state.q_rad[joint]))
    return closest, loop.state.position_base_m - p0


def test_drawn_back_the_arm_stops_joint_2_short_of_its_limit_without_a_robot_error() -> None:
    q_min = LoopConfig().mock.limits.joints.q_min_rad
    closest, moved = drive(np.array([-1.0, 0.0, 0.0]), DURATION_S, 1, q_min[1])
    assert closest > 0.5 * POSITION_BUFFER_RAD  # held back by the room, not by the robot
    assert abs(closest - POSITION_BUFFER_RAD) < 0.005, closest  # at the buffer: it got there
    assert moved[0] < -0.3, moved  # the end effector followed as far as the joints allowed


@pytest.mark.parametrize(("direction", "axis"), [((0.0, 0.0, 1.0), 2), ((1.0, 0.0, 0.0), 0)],
                         ids=["up", "+x"])
def test_stretched_out_the_arm_stops_short_of_the_stretched_elbow_without_a_robot_error(
        direction: tuple[float, float, float], axis: int) -> None:
    stretched = PandaKinematics().elbow_stretched_q4_rad
    closest, moved = drive(np.array(direction), 3.0, 3, stretched, after_ticks=300)
    assert closest > ELBOW_STRETCH_MARGIN_RAD - 0.005  # held back by the room
    assert closest < ELBOW_STRETCH_MARGIN_RAD + 0.01, closest  # and it got there
    assert moved[axis] > 0.32, moved  # as far as the stretch allows: farther than before


def test_drawn_back_over_the_base_two_joints_at_their_ends_and_still_no_robot_error() -> None:
    """Drawn back for 3.6 s (0.62 m, over the base) joint 2 and then joint 6 reach their lower
    ends, and with orientation kept the arm has no way left along the reference. The robot
    stopped there with joint 4's acceleration error (1.13×) while the guard neither knew the
    robot's own null-space motion nor kept acceleration rooms before velocity rooms when no
    command kept both (kinematics/joint_rate_map.py, trajectory/limit_guard.py); now the arm
    comes to rest with joint 6 short of its limit."""
    q_min = LoopConfig().mock.limits.joints.q_min_rad
    closest, moved = drive(np.array([-1.0, 0.0, 0.0]), 3.6, 5, q_min[5], after_ticks=300)
    assert closest > 0.0  # joint 6 short of its limit (and no robot error on the way)
    assert moved[0] < -0.6, moved

