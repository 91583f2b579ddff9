"""The loop writes the streamer's lag-recovery skips into its state slot, where the node reads
them for StreamerStatus.skipped_samples (the node and the report are covered by the franky-sim
and recording tests that read that field)."""

from __future__ import annotations

import numpy as np

from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerConfig


def _run(burst: int) -> tuple[int, int]:
    """Samples every 5 ms (a slow 2 Hz sway); at 1.5 s the producer jumps `burst` samples ahead."""
    config = LoopConfig(backend="mock", realtime=False, streamer=StreamerConfig(target_fill=4),
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    p0 = loop.state.position_base_m.copy()
    sent = 0

    def push(k: int) -> None:
        t = (k + 1) * 0.005
        y, v = 0.01 * np.sin(np.pi * t), 0.01 * np.pi * np.cos(np.pi * t)
        channels.ring.push(ReferenceSample.from_arrays(
            k, t, 0.005, 0, p0 + np.array([0.0, y, 0.0]), [0.0, v, 0.0]))

    for tick in range(3000):
        if tick % 5 == 0:
            push(sent)
            sent += 1
            if tick == 1500:
                for _ in range(burst):
                    push(sent)
                    sent += 1
        loop.tick()
    assert loop.state.error is None
    ints = channels.state.record.view(np.int64)
    return int(ints[L.S_SKIPPED]), loop.streamer.stats.skipped


def test_skipped_samples_reach_the_state_slot():
    published, counted = _run(burst=12)
    assert counted >= 8  # the excess above the target was skipped
    assert published == counted


def test_no_skips_without_a_burst():
    assert _run(burst=0) == (0, 0)
