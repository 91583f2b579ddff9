from __future__ import annotations

import math

import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.simulation.realtime_pacer import RealtimePacer


class FakeClock:
    def __init__(self) -> None:
        self.now_ns = 1_000_000_000

    def __call__(self) -> int:
        return self.now_ns


class FakeSimulation:
    """Steps of 1 ms; each step costs ``cost_ns`` of fake wall time."""

    def __init__(self, clock: FakeClock, cost_ns: int) -> None:
        self.clock = clock
        self.cost_ns = cost_ns
        self.steps = 0

    @property
    def sim_time_s(self) -> float:
        return self.steps * 1e-3

    def advance_to(self, sim_time_s: float) -> int:
        n = math.floor((sim_time_s - self.sim_time_s) / 1e-3 + 1e-9)
        n = max(n, 0)
        self.steps += n
        self.clock.now_ns += n * self.cost_ns
        return n


def test_a_fast_simulation_keeps_up_and_reports_its_raw_speed():
    clock = FakeClock()
    simulation = FakeSimulation(clock, cost_ns=10_000)  # 100x faster than real time
    pacer = RealtimePacer(clock)
    pacer.start(simulation.sim_time_s)
    for _ in range(30):
        clock.now_ns += 33_333_333
        report = pacer.advance(simulation)
        assert not report.behind
        assert 0.0 <= report.lag_s < 2e-3
    assert report.compute_realtime_factor == pytest.approx(100.0)
    assert report.realtime_factor == pytest.approx(1.0, abs=0.01)
    assert pacer.behind_count == 0


def test_a_slow_simulation_is_reported_behind_and_resynced():
    clock = FakeClock()
    simulation = FakeSimulation(clock, cost_ns=2_000_000)  # half real-time speed
    pacer = RealtimePacer(clock, max_lag_s=0.05, resync_lag_s=0.5)
    pacer.start()
    reports = []
    for _ in range(10):
        clock.now_ns += 100_000_000
        reports.append(pacer.advance(simulation))
    assert reports[-1].compute_realtime_factor == pytest.approx(0.5)
    assert any(report.behind for report in reports)
    assert any(report.resynced for report in reports)
    assert pacer.resync_count >= 1 and pacer.dropped_time_s > 0.5
    assert pacer.behind_count == sum(report.behind for report in reports)


def test_a_realtime_factor_of_two_runs_the_simulation_twice_as_fast():
    clock = FakeClock()
    simulation = FakeSimulation(clock, cost_ns=0)
    pacer = RealtimePacer(clock, realtime_factor=2.0)
    pacer.start()
    clock.now_ns += 200_000_000
    report = pacer.advance(simulation)
    assert report.sim_time_s == pytest.approx(0.4)
    assert math.isinf(report.compute_realtime_factor)


def test_using_the_pacer_before_start_is_an_error():
    with pytest.raises(ConfigError, match=r"start\(\) must be called"):
        RealtimePacer(FakeClock()).target_sim_time_s()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"realtime_factor": 0.0}, "realtime_factor must be > 0"),
        ({"max_lag_s": -1.0}, "max_lag_s must be > 0"),
        ({"max_lag_s": 0.2, "resync_lag_s": 0.1}, "resync_lag_s must be >= max_lag_s"),
    ],
)
def test_invalid_pacer_settings_are_rejected_naming_them(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        RealtimePacer(FakeClock(), **kwargs)


def test_after_a_long_stall_one_call_computes_at_most_the_resync_lag():
    clock = FakeClock()
    simulation = FakeSimulation(clock, cost_ns=10_000)
    pacer = RealtimePacer(clock, max_lag_s=0.05, resync_lag_s=0.5)
    pacer.start()
    clock.now_ns += 10_000_000_000  # 10 s stall (e.g. the process was suspended)
    report = pacer.advance(simulation)
    assert report.sim_time_s == pytest.approx(0.5)
    assert report.resynced and report.behind
    clock.now_ns += 33_333_333
    assert not pacer.advance(simulation).behind
