"""SimSession, mbs_sim's decisions, driven by a virtual clock."""

from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.effort import EffortFilter, EffortFilterConfig
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.model import InteractiveModel
from exucobot_bridge.simulation.sim_session import Phase, SimSession, SimSessionConfig

FRAME = "panda_link0"
START_M = (0.3, 0.0, 0.5)


class Clock:
    def __init__(self) -> None:
        self.now_ns = 1_000_000_000

    def __call__(self) -> int:
        return self.now_ns


@pytest.fixture
def clock() -> Clock:
    return Clock()


def make_session(clock: Clock, **config: object) -> SimSession:
    model = InteractiveModel.load("pendulum")
    return SimSession(model, EffortFilter(EffortFilterConfig(calibration_samples=5)),
                      SimSessionConfig(**config), clock)  # type: ignore[arg-type]


def calibrate(session: SimSession, clock: Clock) -> None:
    for i in range(5):
        session.on_wrench(FRAME, np.full(6, 0.01 * i), clock.now_ns)


def tick(session: SimSession, clock: Clock, subscribers: int = 0):
    clock.now_ns += 5_000_000
    return session.tick(clock.now_ns, subscribers)


def test_it_starts_only_with_a_start_pose_and_a_calibrated_filter(clock) -> None:
    session = make_session(clock)
    assert tick(session, clock).sample is None
    session.on_pose(FRAME, START_M, clock.now_ns)
    assert tick(session, clock).sample is None and session.phase is Phase.WAITING
    calibrate(session, clock)
    first = tick(session, clock)
    assert session.phase is Phase.RUNNING and not session.needs_start_pose
    assert any("simulation running" in e.text for e in first.events)
    sample = tick(session, clock).sample
    assert sample is not None and sample.sequence == 1
    np.testing.assert_allclose(sample.position_base_m, START_M, atol=1e-6)


def test_a_pose_or_wrench_in_another_frame_is_ignored_and_named_once_a_second(clock) -> None:
    session = make_session(clock)
    event = session.on_pose("world", START_M, clock.now_ns)
    assert event is not None and "'world', expected 'panda_link0'" in event.text
    assert session.on_pose("world", START_M, clock.now_ns + 10) is None  # rate-limited
    assert session.start_pose_base_m is None
    assert session.on_wrench("world", np.zeros(6), clock.now_ns) is not None
    assert session.rejected_wrenches == 1


def test_waiting_is_reported_every_timeout_naming_what_is_missing(clock) -> None:
    session = make_session(clock, start_pose_timeout_s=1.0)
    texts = [e.text for _ in range(450) for e in tick(session, clock).events]
    assert len(texts) == 2 and all("no start pose on /franka/ee_pose" in t for t in texts)
    session.on_pose(FRAME, START_M, clock.now_ns)
    texts = [e.text for _ in range(250) for e in tick(session, clock).events]
    assert texts and "calibration 0/5 wrench samples" in texts[0]


def test_the_first_start_waits_for_the_subscribers_to_match_and_settle(clock) -> None:
    session = make_session(clock, wait_for_subscribers=2, subscribers_settle_s=0.1)
    session.on_pose(FRAME, START_M, clock.now_ns)
    calibrate(session, clock)
    assert all(tick(session, clock, 1).sample is None for _ in range(100))
    waited = 0
    while session.phase is Phase.WAITING:
        tick(session, clock, 2)
        waited += 1
    assert waited == 21  # 0.1 s settle at 5 ms ticks, then the start tick


def test_states_are_due_at_60_hz_on_average_from_200_hz_samples(clock) -> None:
    session = make_session(clock)
    session.on_pose(FRAME, START_M, clock.now_ns)
    calibrate(session, clock)
    ticks = [tick(session, clock) for _ in range(2001)]
    due_at = [t.sample.sim_time_s for t in ticks if t.sample is not None and t.state_due]
    intervals_ms = np.round(np.diff(due_at) * 1e3)
    assert set(intervals_ms) == {15.0, 20.0}
    assert len(due_at) == pytest.approx(60 * 10, abs=1)


def test_a_reflex_pauses_and_recovery_reanchors_at_the_new_start_pose(clock) -> None:
    session = make_session(clock)
    session.on_pose(FRAME, START_M, clock.now_ns)
    calibrate(session, clock)
    for _ in range(20):
        tick(session, clock)
    event = session.on_robot_status("reflex", "cartesian_reflex")
    assert event is not None and "cartesian_reflex" in event.text
    assert session.phase is Phase.PAUSED and tick(session, clock).sample is None
    sim_paused_s = session.model.sim_time_s
    session.on_robot_status("idle", "")
    assert session.needs_start_pose and session.phase is Phase.WAITING
    moved = (0.35, 0.05, 0.45)
    session.on_pose(FRAME, moved, clock.now_ns)
    tick(session, clock)
    sample = tick(session, clock).sample
    assert sample is not None and sample.sequence == 20  # 19 before the reflex
    np.testing.assert_allclose(sample.position_base_m, moved, atol=1e-6)
    assert sample.sim_time_s == pytest.approx(sim_paused_s + 0.005, abs=1e-9)


def test_falling_behind_real_time_is_counted_and_reported_at_most_once_a_second(clock) -> None:
    session = make_session(clock, max_lag_s=0.02, resync_lag_s=0.02)
    session.on_pose(FRAME, START_M, clock.now_ns)
    calibrate(session, clock)
    tick(session, clock)
    events = []
    for _ in range(10):
        clock.now_ns += 100_000_000  # a stalled timer: 100 ms between ticks
        events += session.tick(clock.now_ns, 0).events
    assert session.behind_reports == 10
    assert sum("behind real time" in e.text for e in events) == 1


def test_after_a_stalled_timer_one_sample_per_period_covers_the_stall(clock) -> None:
    session = make_session(clock)
    session.on_pose(FRAME, START_M, clock.now_ns)
    calibrate(session, clock)
    for _ in range(3):
        tick(session, clock)
    clock.now_ns += 300_000_000  # 0.3 s without a tick: more than streamer.max_duration_s
    samples = session.tick(clock.now_ns, 0).samples
    assert len(samples) == 60
    assert [s.sequence for s in samples] == list(range(3, 63))
    assert all(s.duration_s == pytest.approx(0.005, abs=1e-9) for s in samples)


@pytest.mark.parametrize(("field", "value", "message"), [
    ("sample_rate_hz", 0.0, "sample_rate_hz=0.0 must be in"),
    ("wait_for_subscribers", -1, r"wait_for_subscribers=-1 must be in \[0, 100\]"),
    ("wait_for_subscribers", 1.5, "wait_for_subscribers=1.5"),
    ("max_lag_s", float("nan"), "max_lag_s=nan"),
    ("base_frame", "", "base_frame must not be empty"),
])
def test_a_bad_session_parameter_is_named(field, value, message) -> None:
    with pytest.raises(ConfigError, match=message):
        SimSessionConfig(**{field: value})
