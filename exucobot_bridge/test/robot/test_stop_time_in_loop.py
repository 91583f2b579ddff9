"""Stop time after a reference stall, in robot time, from 0.1, 0.3 and 0.5 m/s (the envelope's
top speed) along x, y, z and a diagonal: the buffer plays out, the streamer holds for
`hold_timeout_s`, then ramps to rest along the direction of motion with the envelope's whole
acceleration (0.9 of it: the planner's margin) -- within the robot's limits (the mock judges
every command), never coasting. The bound is the model's: playout + hold + v/a + a/j."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig, envelope_profile
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerConfig

RAMP_UP_S = 0.6
CRUISE_S = 0.05
DIRECTIONS = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, -1.0),
              "diagonal": (1.0 / math.sqrt(3), 1.0 / math.sqrt(3), -1.0 / math.sqrt(3))}


def _stop_ms(speed_m_s: float, direction: tuple[float, float, float]) -> tuple[float, float]:
    """(ms from the last sample's due time to rest, the model's bound in ms)."""
    config = LoopConfig(backend="mock", realtime=False, streamer=StreamerConfig(target_fill=4),
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    p0 = loop.state.position_base_m.copy()
    u = np.array(direction)
    samples = round((RAMP_UP_S + CRUISE_S) / 0.005)
    speeds = []
    for tick in range(samples * 5 + 1500):
        if tick % 5 == 0 and tick // 5 < samples:
            t = (tick + 5) * 1e-3
            if t < RAMP_UP_S:  # a cosine ramp up to the speed: a = v·π/(2 T) at most
                s = speed_m_s * (t - RAMP_UP_S / math.pi * math.sin(math.pi * t / RAMP_UP_S)) / 2
                v = speed_m_s * (1.0 - math.cos(math.pi * t / RAMP_UP_S)) / 2
            else:
                s = speed_m_s * RAMP_UP_S / 2 + speed_m_s * (t - RAMP_UP_S)
                v = speed_m_s
            channels.ring.push(ReferenceSample.from_arrays(tick // 5, t, 0.005, 0, p0 + u * s,
                                                           u * v))
        loop.tick()
        speeds.append(float(np.linalg.norm(channels.state.record[L.S_TWIST:L.S_TWIST + 3])))
    assert loop.state.error is None, channels.read_text()["last_error"]
    last_due_ms = samples * 5
    speeds_a = np.array(speeds)
    rest_ms = last_due_ms + int(np.argmax(speeds_a[last_due_ms:] == 0.0))
    assert np.all(speeds_a[rest_ms:] == 0.0), "it coasts"
    env = envelope_profile(config)
    a, j = 0.9 * env.translation_acceleration_m_s2, 0.9 * env.translation_jerk_m_s3
    playout_s = config.streamer.target_fill * 0.005  # what was buffered when samples stopped
    bound_ms = (playout_s + config.streamer.hold_timeout_s + speed_m_s / a + a / j) * 1e3 + 2.0
    return rest_ms - last_due_ms, bound_ms


@pytest.mark.parametrize("direction", list(DIRECTIONS))
@pytest.mark.parametrize("speed_m_s", [0.1, 0.3, 0.5])
def test_a_stall_brings_the_robot_to_rest_within_hold_and_a_full_budget_ramp(speed_m_s,
                                                                            direction):
    stop_ms, bound_ms = _stop_ms(speed_m_s, DIRECTIONS[direction])
    print(f"{speed_m_s} m/s along {direction}: at rest {stop_ms:.0f} ms after the last sample "
          f"was due (bound {bound_ms:.0f} ms)")
    assert stop_ms <= bound_ms
