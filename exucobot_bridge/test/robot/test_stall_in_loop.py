"""A reference stall in the 1 kHz loop, in robot time: hold the last velocity for
hold_timeout_s, then ramp to rest within the limits in at most 200 ms; never coast."""

from __future__ import annotations

import numpy as np

from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerConfig, StreamerState

RAMP_BOUND_TICKS = 200  # issue #5: ramp to zero within 200 ms


def test_stall_holds_then_ramps_to_rest_within_200_ms_and_the_robot_stays_put():
    config = LoopConfig(backend="mock", realtime=False, streamer=StreamerConfig(target_fill=4),
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    p0 = loop.state.position_base_m.copy()
    states: list[StreamerState] = []
    twists: list[np.ndarray] = []
    for tick in range(2500):
        if tick % 5 == 0 and tick <= 500:  # stall at 0.5 s, at the peak speed 94 mm/s
            t = (tick + 5) * 1e-3
            y = 0.03 * (1.0 - np.cos(np.pi * t))
            v = 0.03 * np.pi * np.sin(np.pi * t)
            channels.ring.push(ReferenceSample.from_arrays(
                tick // 5, t, 0.005, 0, p0 + np.array([0.0, y, 0.0]), [0.0, v, 0.0]))
        loop.tick()
        states.append(loop.streamer.state)
        twists.append(channels.state.record[L.S_TWIST:L.S_TWIST + 6].copy())
    assert loop.state.error is None  # the mock judges every command like the robot does
    hold = states.index(StreamerState.HOLDING)
    ramp = states.index(StreamerState.RAMPING_DOWN)
    speeds = np.linalg.norm(np.array(twists)[:, :3], axis=1)
    zero = ramp + int(np.argmax(speeds[ramp:] == 0.0))
    assert speeds[hold] > 0.05  # it was moving when the samples stopped
    assert abs((ramp - hold) - config.streamer.hold_timeout_s * 1000) <= 1  # ticks = ms
    assert 0 < zero - ramp <= RAMP_BOUND_TICKS, f"ramp took {zero - ramp} ms"
    assert np.all(speeds[zero:] == 0.0)  # never coasts
    rest = np.array(loop.state.position_base_m)
    for _ in range(500):
        loop.tick()
    assert np.linalg.norm(loop.state.position_base_m - rest) < 1e-4
