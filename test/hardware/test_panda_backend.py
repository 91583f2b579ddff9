"""The panda backend (panda-py, libfranka 0.9.2 callback) and the callback-driven control loop,
against a fake robot honouring panda-py's callback contract over the MockPanda (panda_fake.py
says why no simulator can be used). The fake calls back once per robot millisecond and nothing
reads the wall clock, so the bounds are tight: no load can change a verdict."""

from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.backend import RobotConnectionError
from exucobot_bridge.robot.franka_config import FrankaConfig
from exucobot_bridge.robot.mock_panda import MockPandaConfig
from exucobot_bridge.robot.panda_backend import PandaBackend
from exucobot_bridge.trajectory.limit_profiles import PANDA
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from hardware import panda_fake
from hardware.panda_fake import FakeLog, Robot

SAMPLE_PERIOD_TICKS = 5  # 200 Hz references


@pytest.fixture(autouse=True)
def fresh_fake():
    Robot.log, Robot.refuse, Robot.before_tick = FakeLog(), False, None
    Robot.mock_config = MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0)
    yield
    Robot.before_tick = None


def make_loop(**franka: object) -> tuple[ControlLoop, LoopChannels]:
    config = LoopConfig(backend="panda", franka=FrankaConfig(robot_ip="172.16.0.2",
                                                             realtime_config="ignore", **franka))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    return ControlLoop(config, PandaBackend(config.franka, library=panda_fake), channels), channels


def write_command(channels: LoopChannels, index: int) -> None:
    command = np.zeros(L.COMMAND_WORDS)
    channels.command.read_into(command)
    command[index] += 1
    channels.command.write(command)


def feeder(loop: ControlLoop, channels: LoopChannels, reference, stop_at_tick: int):
    """before_tick hook: a 200 Hz reference stream reference(t_s) -> position, with its
    velocity and acceleration (central differences, as mbs_sim sends the model's), then a
    stop. A jump (the step test) has zero derivatives away from the step."""
    p0 = loop.state.position_base_m.copy()
    sequence = [0]

    def hook(robot: Robot, tick: int) -> None:
        if tick % SAMPLE_PERIOD_TICKS == 0 and tick < stop_at_tick - 300:
            t = (tick + SAMPLE_PERIOD_TICKS) * 1e-3
            h = 1e-4
            before, here, after = reference(t - h), reference(t), reference(t + h)
            velocity = (after - before) / (2 * h)
            acceleration = (after - 2 * here + before) / h**2
            if np.abs(velocity).max() > 10.0:  # across a jump: no derivative to send
                velocity = acceleration = np.zeros(3)
            channels.ring.push(ReferenceSample.from_arrays(
                sequence[0], t, SAMPLE_PERIOD_TICKS * 1e-3, 0, p0 + here, velocity,
                acceleration))
            sequence[0] += 1
        if tick == stop_at_tick:
            write_command(channels, L.C_STOP)

    return p0, hook


def test_panda_follows_the_reference_through_the_callback_and_finishes_with_zero_twist():
    loop, channels = make_loop()
    measured: list[np.ndarray] = []
    p0, feed = feeder(loop, channels, lambda t: np.array([0.0, 0.03 * np.sin(np.pi * t), 0.0]),
                      stop_at_tick=2500)

    def hook(robot: Robot, tick: int) -> None:
        feed(robot, tick)
        measured.append(robot.mock.state.position_base_m - p0)
    Robot.before_tick = hook
    loop.run()
    log = Robot.log
    assert log.connected_to == "172.16.0.2" and log.motions == 1 and not log.aborted
    assert log.limit_rate == [False]
    # collision thresholds reach the robot: joint torques (lower, upper), Cartesian (lower, upper)
    assert log.collision_behavior[2] == [40.0, 40.0, 40.0, 50.0, 50.0, 50.0]
    assert len(log.finished_commands) == 1 and not np.any(log.finished_commands[0])
    assert loop.finished and channels.read_text()["last_error"] == ""
    y = np.array(measured)[:, 1]
    # the 30 mm sine was played out: the mock follows the commanded twist without loss, so only
    # the playout's interpolation between the 5 ms samples separates it from the sine's peak
    assert y.max() == pytest.approx(0.03, abs=5e-4)
    assert abs(y[-1]) < 0.03 and np.max(np.abs(log.commands[-1])) == 0.0


def test_reference_jump_beyond_the_limits_is_clamped_and_never_aborts_the_motion():
    loop, channels = make_loop()
    p0, hook = feeder(loop, channels, lambda t: np.array([0.0, 0.0, 0.10 if t > 0.3 else 0.0]),
                      stop_at_tick=2000)
    Robot.before_tick = hook
    loop.run()
    assert Robot.log.aborted == [] and loop.finished
    assert loop.streamer.stats.clamps > 0 or loop.streamer.stats.rejected > 0
    twists = np.array(Robot.log.commands)
    speeds = np.linalg.norm(twists[:, :3], axis=1)
    assert speeds.max() <= PANDA.translation_velocity_m_s
    # it got there, within the limits: the mock loses no travel, so to within 0.1 mm
    assert abs(loop.state.position_base_m[2] - p0[2] - 0.10) < 1e-4


def test_reflex_stops_the_motion_is_named_and_recovers_only_when_asked():
    Robot.mock_config = MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0,
                                        collision_force_threshold_n=20.0)
    loop, channels = make_loop()
    _, feed = feeder(loop, channels, lambda t: np.zeros(3), stop_at_tick=10**9)

    def hook(robot: Robot, tick: int) -> None:
        feed(robot, tick)
        robot.mock.set_user_wrench_base(np.array([30.0, 0, 0, 0, 0, 0]) if 500 <= tick < 600
                                        and Robot.log.motions == 1 else np.zeros(6))
        if Robot.log.motions == 2 and tick == 300:
            write_command(channels, L.C_STOP)
    Robot.before_tick = hook
    loop.run(max_ticks=3000)  # the reflex, then the loop idles reading the robot
    assert Robot.log.aborted == ["cartesian_reflex"] and Robot.log.motions == 1
    assert channels.read_text()["last_error"].startswith("cartesian_reflex")
    assert loop.state.error == "cartesian_reflex" and not loop.finished
    write_command(channels, L.C_RECOVER)
    loop.run()
    assert Robot.log.motions == 2 and loop.finished and loop.state.error is None


def test_unreachable_panda_is_named():
    Robot.refuse = True
    with pytest.raises(RobotConnectionError, match=r"cannot connect to the Panda at 172\.16\.0\.2"):
        make_loop()
