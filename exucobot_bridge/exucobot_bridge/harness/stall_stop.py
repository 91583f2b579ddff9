"""A stall of the references at a given speed, in robot time: how long the loop takes to bring
the mock Panda to rest, and what the model says it may take.

The real control loop and mock Panda (its joints judged as the robot judges them), stepped tick
by tick with no wall clock: references ramp up (a cosine, so the ramp itself is within limits)
to `speed_m_s` along a direction, cruise for 50 ms, then stop coming. The buffer plays out, the
streamer holds for `hold_timeout_s`, then ramps to rest along the direction of motion as hard
as the joint limits at that configuration allow (`stop_joint_margin` of them,
kinematics/stop_budget.py). The model's bound is playout + hold + v/a + a/j with what the stop
was planned with. Used by test/robot/test_stop_time_in_loop.py and benchmarks/bench_stop_time.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerConfig

RAMP_UP_S = 0.6
CRUISE_S = 0.05
SAMPLE_PERIOD_S = 0.005
TARGET_FILL = 4
AFTER_TICKS = 1000
"""Ticks run after the last sample is due: the slowest stop (0.5 m/s straight up, 645 ms) is
then watched at rest for 355 ms more (`coasted`)."""
_D = 1.0 / math.sqrt(3)
DIRECTIONS_BASE: dict[str, tuple[float, float, float]] = {
    "x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, -1.0),
    "-x": (-1.0, 0.0, 0.0), "-y": (0.0, -1.0, 0.0), "up": (0.0, 0.0, 1.0),
    "diagonal": (_D, _D, -_D), "diagonal_back": (-_D, -_D, -_D), "diagonal_up": (-_D, _D, _D)}
"""Unit directions of motion in the base frame ("z" is down, "up" is +z)."""


@dataclass(frozen=True)
class StallStop:
    """rest_ms: from the last sample's due time to the first tick at rest, ms (robot time);
    bound_ms: the model's bound (playout + hold + v/a + a/j + 2 ms); budget_m_s2: the stop's
    acceleration budget from the joint limits (0: none, the planner's share of the envelope);
    planned_m_s2, planned_jerk_m_s3: what the ramp was planned with; error: the robot error
    that ended the motion (None: none); coasted: it moved again after it was at rest."""

    rest_ms: float
    bound_ms: float
    budget_m_s2: float
    planned_m_s2: float
    planned_jerk_m_s3: float
    error: str | None
    coasted: bool


def stall_stop(speed_m_s: float, direction_base: tuple[float, float, float],
               stop_joint_margin: float = LoopConfig.stop_joint_margin) -> StallStop:
    """Run the stall at `speed_m_s` (m/s) along the unit `direction_base`; see the module doc."""
    config = LoopConfig(backend="mock", realtime=False,
                        streamer=StreamerConfig(target_fill=TARGET_FILL),
                        stop_joint_margin=stop_joint_margin,
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    p0 = loop.state.position_base_m.copy()
    u = np.array(direction_base, dtype=float)
    ticks_per_sample = round(SAMPLE_PERIOD_S * 1000)
    samples = round((RAMP_UP_S + CRUISE_S) / SAMPLE_PERIOD_S)
    speeds = []
    for tick in range(samples * ticks_per_sample + AFTER_TICKS):
        if tick % ticks_per_sample == 0 and tick // ticks_per_sample < samples:
            t = (tick + ticks_per_sample) * 1e-3
            if t < RAMP_UP_S:  # a cosine ramp up to the speed: a = v·π/(2 T) at most
                s = speed_m_s * (t - RAMP_UP_S / math.pi * math.sin(math.pi * t / RAMP_UP_S)) / 2
                v = speed_m_s * (1.0 - math.cos(math.pi * t / RAMP_UP_S)) / 2
            else:
                s = speed_m_s * RAMP_UP_S / 2 + speed_m_s * (t - RAMP_UP_S)
                v = speed_m_s
            channels.ring.push(ReferenceSample.from_arrays(
                tick // ticks_per_sample, t, SAMPLE_PERIOD_S, 0, p0 + u * s, u * v))
        loop.tick()
        speeds.append(float(np.linalg.norm(channels.state.record[L.S_TWIST:L.S_TWIST + 3])))
    last_due_ms = samples * ticks_per_sample
    speeds_a = np.array(speeds)
    rest_ms = last_due_ms + int(np.argmax(speeds_a[last_due_ms:] == 0.0))
    stats = loop.streamer.stats
    a, j = stats.last_stop_planned_m_s2, stats.last_stop_planned_jerk_m_s3
    playout_s = config.streamer.target_fill * SAMPLE_PERIOD_S  # buffered when samples stopped
    bound_ms = (playout_s + config.streamer.hold_timeout_s + speed_m_s / a + a / j) * 1e3 + 2.0
    return StallStop(
        rest_ms=float(rest_ms - last_due_ms), bound_ms=bound_ms,
        budget_m_s2=stats.last_stop_acceleration_m_s2, planned_m_s2=a, planned_jerk_m_s3=j,
        error=loop.state.error if loop.state.error is None else
        f"{loop.state.error}: {channels.read_text()['last_error']}",
        coasted=bool(np.any(speeds_a[rest_ms:] != 0.0)))
