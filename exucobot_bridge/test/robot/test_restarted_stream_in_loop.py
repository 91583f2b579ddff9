"""A restarted simulation in the 1 kHz loop, in robot time: after the node's resync request
the loop follows the new stream, whose sequence starts again at 1, from where the robot is --
from rest, or after bringing a moving robot to rest first; within the robot's limits (the mock
judges every command) and without a sample counted late or rejected. Without the resync the
new stream is lost to the old one's sequence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerConfig, StreamerState

AMPLITUDE_M = 0.03
PERIOD_S = 1.0


def _loop() -> tuple[ControlLoop, LoopChannels]:
    config = LoopConfig(backend="mock", realtime=False, streamer=StreamerConfig(target_fill=4),
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    return ControlLoop(config, MockPanda(config.mock), channels), channels


def _feed(loop: ControlLoop, channels: LoopChannels, start: np.ndarray, ticks: int,
          publish: bool = True) -> list[float]:
    """`ticks` ms of a stream whose sequence starts at 1 and whose sim time at 0, swinging along
    y from `start` (published when `publish`); the y of the measured end effector per tick."""
    ys = []
    w = 2.0 * math.pi / PERIOD_S
    for tick in range(ticks):
        if publish and tick % 5 == 0:
            t = (tick + 5) * 1e-3
            y = AMPLITUDE_M * (1.0 - math.cos(w * t))
            channels.ring.push(ReferenceSample.from_arrays(
                tick // 5 + 1, t, 0.005, 0, start + np.array([0.0, y, 0.0]),
                [0.0, AMPLITUDE_M * w * math.sin(w * t), 0.0]))
        loop.tick()
        ys.append(float(loop.state.position_base_m[1]))
    return ys


def _resync(loop: ControlLoop) -> None:
    loop.ch.command.write(np.array([0.0, 0.0, 1.0]))  # what LoopProcess.request_resync writes


@pytest.mark.parametrize("first_run_ms", [3000, 250], ids=["first-run-ended", "still-moving"])
def test_a_restarted_stream_is_followed_from_where_the_robot_is(first_run_ms):
    loop, channels = _loop()
    _feed(loop, channels, loop.state.position_base_m.copy(), first_run_ms)
    if first_run_ms == 3000:  # the first run ended: the robot came to rest on its own
        _feed(loop, channels, loop.state.position_base_m.copy(), 500, publish=False)
    moving = bool(np.any(channels.state.record[L.S_TWIST:L.S_TWIST + 3]))
    assert moving == (first_run_ms == 250)
    late_before = loop.streamer.stats.late
    _resync(loop)
    start = loop.state.position_base_m.copy()
    ys = _feed(loop, channels, start, 1000)
    assert loop.state.error is None  # every command within the robot's limits
    assert loop.resyncs == 1 and loop.streamer.state is StreamerState.PLAYING
    stats = loop.streamer.stats
    assert stats.late == 0 and stats.rejected == 0, stats
    swing = max(ys) - min(ys)
    print(f"first run {first_run_ms} ms, moving at the resync: {moving}; late before "
          f"{late_before}; second run swings {swing * 1e3:.1f} mm")
    # the second run is followed: within 1 s it swings its whole 60 mm peak to peak, less what
    # the robot spent coming to rest first
    assert swing > (2 * AMPLITUDE_M) * (0.6 if moving else 0.9)


def test_without_the_resync_the_new_stream_is_lost_to_the_old_ones_sequence():
    """What the issue saw: the restarted stream's samples counted late (its sequence starts
    again) or rejected as position jumps (its sim time starts again too; with
    admission_factor 10 none here), and the robot does not move."""
    loop, channels = _loop()
    _feed(loop, channels, loop.state.position_base_m.copy(), 3000)
    _feed(loop, channels, loop.state.position_base_m.copy(), 500, publish=False)
    ys = _feed(loop, channels, loop.state.position_base_m.copy(), 1000)
    stats = loop.streamer.stats
    assert stats.late + stats.rejected == 200 and stats.late > 0, stats
    assert max(ys) - min(ys) < 1e-6
