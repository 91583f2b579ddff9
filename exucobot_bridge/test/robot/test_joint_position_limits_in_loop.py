"""A reference that leads a joint to the end of its range, in robot time: the real control
loop and mock Panda (which judges the joint positions as the robot does), tick by tick.

Drawn back along -x at 0.2 m/s from the ready pose, the arm folds until joint 2 reaches its
lower limit (-1.7628 rad) after about 1.8 s. Before the guard knew the joints' positions the
robot stopped there with `cartesian_motion_generator_joint_position_limits_violation`; the
joint map's velocity rooms now shrink towards each end of a range (the stopping speed,
kinematics/joint_rate_map.py), and the map is rebuilt every `joint_map_ticks_near_limits` ticks
there: the joint comes to rest POSITION_BUFFER_RAD short of its limit, and the end effector
follows the reference as far as the other joints allow.
"""

from __future__ import annotations

import math

import numpy as np

from exucobot_bridge.kinematics.joint_rate_map import POSITION_BUFFER_RAD
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerConfig

SPEED_M_S, RAMP_S, DURATION_S = 0.2, 0.5, 2.5


def test_drawn_back_the_arm_stops_joint_2_short_of_its_limit_without_a_robot_error() -> None:
    config = LoopConfig(backend="mock", realtime=False, streamer=StreamerConfig(target_fill=4),
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    p0 = loop.state.position_base_m.copy()
    q_min = np.asarray(config.mock.limits.joints.q_min_rad)
    direction = np.array([-1.0, 0.0, 0.0])
    closest, sequence = math.inf, 0
    ticks = round(DURATION_S * 1000)
    for tick in range(ticks + 1000):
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
        closest = min(closest, float(loop.state.q_rad[1] - q_min[1]))
    assert closest > 0.5 * POSITION_BUFFER_RAD  # held back by the room, not by the robot
    assert abs(closest - POSITION_BUFFER_RAD) < 0.005, closest  # at the buffer: it got there
    moved = loop.state.position_base_m - p0
    assert moved[0] < -0.3, moved  # the end effector followed as far as the joints allowed
