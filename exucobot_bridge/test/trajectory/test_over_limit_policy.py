"""A reference livelier than the envelope (a ±15 mm sinusoid asking 3 m/s² against 1.5 m/s²,
the issue's stiffer model): every policy stays within the envelope and admits every sample
(judged against the robot's own limits); 'pursue', 'rejoin' and 'track' are back on the
reference once it is at rest ('track' within its rejoin tolerance), 'clamp' keeps the offset it
lost; 'pursue' stays closer to the swing than 'rejoin' and 'track'."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exucobot_bridge.loop.loop_config import READY_POSE_ENVELOPE, LoopConfig, envelope_profile
from exucobot_bridge.trajectory.limit_guard import backward_euler_peaks, within_limits
from exucobot_bridge.trajectory.limit_profiles import PANDA
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer import Streamer, StreamerConfig
from exucobot_bridge.trajectory.streamer_config import OVER_LIMIT_POLICIES

ENVELOPE = envelope_profile(LoopConfig(joint_limit_margin=0.0, **READY_POSE_ENVELOPE))
AMPLITUDE_M, PEAK_ACCELERATION_M_S2 = 0.015, 3.0
OMEGA = math.sqrt(PEAK_ACCELERATION_M_S2 / AMPLITUDE_M)
SWING_S, TOTAL_S, PERIOD_S = 3.0, 4.5, 0.005
CENTER = (0.4, 0.0, 0.4)


def run(policy: str) -> tuple[Streamer, np.ndarray, np.ndarray]:
    """(streamer, commanded twists, |commanded − reference| per 1 ms tick)."""
    streamer = Streamer(StreamerConfig(over_limit_policy=policy), ENVELOPE, CENTER,
                        admission_profile=PANDA)
    twists, offsets = [], []
    sequence = 0
    for k in range(int(TOTAL_S * 1000)):
        now_ns = k * 1_000_000
        if k % 5 == 0:
            sequence += 1
            t = sequence * PERIOD_S
            moving = t < SWING_S
            phase = OMEGA * min(t, SWING_S)
            x = CENTER[0] + AMPLITUDE_M * math.sin(phase)
            v = AMPLITUDE_M * OMEGA * math.cos(phase) if moving else 0.0
            a = -PEAK_ACCELERATION_M_S2 * math.sin(phase) if moving else 0.0
            streamer.offer(ReferenceSample.from_arrays(
                sequence, t, PERIOD_S, now_ns, np.array([x, CENTER[1], CENTER[2]]),
                np.array([v, 0.0, 0.0]), np.array([a, 0.0, 0.0])), now_ns)
        out = streamer.tick(now_ns)
        twists.append(out.twist_base.copy())
        offsets.append(math.dist(out.commanded_position_base_m, out.position_base_m))
    return streamer, np.array(twists), np.array(offsets)


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[Streamer, np.ndarray, np.ndarray]]:
    return {policy: run(policy) for policy in OVER_LIMIT_POLICIES}


def test_pursue_is_the_default() -> None:
    assert StreamerConfig().over_limit_policy == OVER_LIMIT_POLICIES[0] == "pursue"


@pytest.mark.parametrize("policy", OVER_LIMIT_POLICIES)
def test_every_policy_stays_within_the_envelope_and_admits_every_sample(runs, policy) -> None:
    streamer, twists, _ = runs[policy]
    assert within_limits(backward_euler_peaks(twists), ENVELOPE)
    assert streamer.stats.rejected == 0
    assert streamer.stats.clamps > 0  # the reference asks for more than the envelope


@pytest.mark.parametrize("policy", ["pursue", "rejoin", "track"])
def test_pursue_rejoin_and_track_are_back_on_the_reference_once_it_rests(runs, policy) -> None:
    streamer, _, offsets = runs[policy]
    # pursue and rejoin blend the offset out; track ends within its rejoin tolerance (0.1 mm)
    # and keeps what is left
    bound_m = 1e-4 if policy == "track" else 5e-5
    assert offsets[int((SWING_S + 0.5) * 1000):].max() < bound_m
    stats = streamer.stats
    episode = stats.last_tracking_episode
    assert stats.tracking_episodes >= 1 and episode is not None
    assert episode.duration_s > 0.0 and episode.max_offset_m > 0.0
    # every episode begun is over once the command is back on the reference; the totals hold
    # them all (what the node's log line reads)
    assert stats.finished_tracking_episodes == stats.tracking_episodes, stats
    assert stats.time_off_reference_s >= episode.duration_s
    assert stats.farthest_off_reference_m >= episode.max_offset_m
    assert stats.farthest_off_reference_m > 0.01  # the swing was out of reach by centimetres


def test_pursue_stays_closer_to_the_swing_than_rejoin_and_track(runs) -> None:
    """While the swing asks twice what the envelope allows, 'rejoin' chases the reference's
    velocity at full acceleration and overshoots at every reversal, 'track' re-plans a
    time-optimal arrival at a target that has moved on; the pursuit plays the reference's
    acceleration within the limits and gives up the amplitude it cannot render."""
    swing = slice(0, int(SWING_S * 1000))
    farthest = {p: runs[p][2][swing].max() for p in ("pursue", "rejoin", "track")}
    rms = {p: float(np.sqrt(np.mean(runs[p][2][swing] ** 2))) for p in farthest}
    print("farthest (mm):", {p: round(v * 1e3, 2) for p, v in farthest.items()},
          "RMS (mm):", {p: round(v * 1e3, 2) for p, v in rms.items()})
    assert farthest["pursue"] < 0.75 * min(farthest["rejoin"], farthest["track"]), farthest
    assert rms["pursue"] < 0.75 * min(rms["rejoin"], rms["track"]), rms


def test_clamp_keeps_the_offset_it_lost(runs) -> None:
    streamer, _, offsets = runs["clamp"]
    assert offsets[int((SWING_S + 0.5) * 1000):].min() > 0.01
    assert streamer.stats.tracking_episodes == 0
