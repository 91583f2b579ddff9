"""The tracking watchdog in the 1 kHz loop, in robot time: a robot that executes only part of
its commands, or none, is stopped within limits once it is `tracking_error_bound_m` from where
the commands should have taken it, reported by name, held, and recovered like a robot error; a
robot that executes its commands never trips it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.loop.tracking_watchdog import TrackingWatchdog
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerConfig, StreamerState

BOUND_M = 0.03
AMPLITUDE_M = 0.05
PERIOD_S = 2.0


class PartialPanda(MockPanda):
    """A mock Panda that executes `fraction` of every commanded twist (0: a stalled robot)."""

    def __init__(self, config: MockPandaConfig, fraction: float) -> None:
        super().__init__(config)
        self.fraction = fraction

    def step(self, twist_base: np.ndarray) -> object:
        return super().step(np.asarray(twist_base) * self.fraction)


def _loop(fraction: float) -> tuple[ControlLoop, LoopChannels]:
    config = LoopConfig(backend="mock", realtime=False, streamer=StreamerConfig(target_fill=4),
                        tracking_error_bound_m=BOUND_M,
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    backend = MockPanda(config.mock) if fraction == 1.0 else PartialPanda(config.mock, fraction)
    return ControlLoop(config, backend, channels), channels


def _swing(loop: ControlLoop, channels: LoopChannels, ticks: int, p0: np.ndarray,
           first_tick: int = 0, first_sequence: int = 0) -> list[tuple[str, float, float]]:
    """Feed a 200 Hz reference swinging along y; per tick: (mode, commanded speed m/s,
    distance commanded-measured m)."""
    rows = []
    w = 2.0 * math.pi / PERIOD_S
    for i in range(ticks):
        tick = first_tick + i
        if tick % 5 == 0:
            t = (tick + 5) * 1e-3
            y = AMPLITUDE_M * (1.0 - math.cos(w * t))
            v = AMPLITUDE_M * w * math.sin(w * t)
            channels.ring.push(ReferenceSample.from_arrays(
                first_sequence + tick // 5, t, 0.005, 0, p0 + np.array([0.0, y, 0.0]),
                [0.0, v, 0.0]))
        loop.tick()
        rec = channels.state.record
        mode = L.ROBOT_MODES[int(rec.view(np.int64)[L.S_MODE])]
        speed = float(np.linalg.norm(rec[L.S_TWIST:L.S_TWIST + 3]))
        rows.append((mode, speed, loop._watchdog.max_distance_m))
    return rows


def test_a_robot_that_executes_its_commands_never_trips_the_watchdog():
    loop, channels = _loop(1.0)
    rows = _swing(loop, channels, 2000, loop.state.position_base_m.copy())
    assert loop.state.error is None
    assert all(mode == "move" for mode, _, _ in rows)
    worst = rows[-1][2]
    # the mock's joint-velocity lag plus the tick the command leads the measured state by, at
    # the swing's peak speed: the healthy robot's distance, far below the bound
    v_max = AMPLITUDE_M * 2.0 * math.pi / PERIOD_S
    lag_m = v_max * (MockPandaConfig().velocity_lag_s + 1e-3)
    print(f"largest commanded-measured distance {worst * 1e3:.3f} mm (lag {lag_m * 1e3:.3f} mm)")
    assert 0.9 * lag_m < worst < lag_m
    assert channels.read_text()["last_error"] == ""


@pytest.mark.parametrize("fraction", [0.5, 0.0], ids=["executes-half", "stalled"])
def test_a_robot_that_does_not_go_where_it_is_sent_is_stopped_held_and_recovered(fraction):
    loop, channels = _loop(fraction)
    p0 = loop.state.position_base_m.copy()
    rows = _swing(loop, channels, 2000, p0)
    modes = [m for m, _, _ in rows]
    assert "tracking_error" in modes
    fired = modes.index("tracking_error")
    assert loop.state.error is None  # the mock judged every command: within the robot's limits
    text = channels.read_text()["last_error"]
    assert text.startswith("tracking_error_exceeded: the end effector is ") and \
        f"(bound {BOUND_M * 1e3:.1f} mm" in text, text
    distance_mm = float(text.split("is ")[1].split(" mm")[0])
    # fired at the first tick beyond the bound: one tick's motion past it at most
    assert BOUND_M * 1e3 < distance_mm < BOUND_M * 1e3 + 0.2
    speeds = np.array([s for _, s, _ in rows])
    at_rest = fired + int(np.argmax(speeds[fired:] == 0.0))
    assert speeds[fired] > 0.0 and at_rest > fired
    assert at_rest - fired <= 200  # the streamer's stop ramp from the envelope's speeds
    assert np.all(speeds[at_rest:] == 0.0)  # held: later references do not move it
    assert all(m == "tracking_error" for m in modes[fired:])
    assert loop.streamer.state is StreamerState.STOPPED
    # recovered like a robot error: a new stream anchored where the robot is
    loop.ch.command.write(np.array([0.0, 1.0]))
    after = _swing(loop, channels, 50, loop.state.position_base_m.copy(), first_tick=2000,
                   first_sequence=1000)
    assert after[-1][0] == "move"
    assert loop.streamer.state is not StreamerState.STOPPED


def test_the_watchdog_names_a_bad_bound_and_takes_nan_as_beyond_it():
    with pytest.raises(ConfigError, match=r"tracking_error_bound_m=0\.0 must be a positive"):
        TrackingWatchdog(0.0)
    with pytest.raises(ConfigError, match="tracking_error_bound_m=nan"):
        LoopConfig(tracking_error_bound_m=float("nan"))
    dog = TrackingWatchdog(0.03)
    assert dog.check(np.zeros(3), np.array([0.0, 0.03, 0.0]), 0) is None
    exceeded = dog.check(np.zeros(3), np.array([np.nan, 0.0, 0.0]), 7)
    assert exceeded is not None and exceeded.time_ns == 7
