"""The user wrench (`/franka/user_wrench`, the mock's input) is applied `user_wrench_delay_s`
after it was sent, so a node stall shorter than the delay does not change what the robot feels
— the property that makes a replayed push repeat."""

from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.loop.user_wrench_playout import (
    UserWrenchArrivals,
    UserWrenchPlayout,
    UserWrenchRing,
)
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig

MS = 1_000_000


def ring() -> UserWrenchRing:
    return UserWrenchRing(bytearray(UserWrenchRing.nbytes()))


def force(fx: float) -> np.ndarray:
    return np.array([fx, 0.0, 0.0, 0.0, 0.0, 0.0])


def test_a_wrench_applies_its_delay_after_it_was_sent_and_ends_after_the_timeout():
    r = ring()
    playout = UserWrenchPlayout(r, delay_s=0.05, timeout_s=0.2)
    r.push(1000 * MS, force(3.0))
    assert playout.wrench_at(1049 * MS)[0] == 0.0  # not yet due
    assert playout.wrench_at(1050 * MS)[0] == 3.0
    assert playout.wrench_at(1249 * MS)[0] == 3.0  # held while fresh
    assert playout.wrench_at(1250 * MS)[0] == 0.0  # due 200 ms ago: the hand let go


def test_wrenches_that_arrive_together_still_apply_one_by_one_when_due():
    r = ring()
    playout = UserWrenchPlayout(r, delay_s=0.05, timeout_s=0.2)
    for k in range(8):  # sent every 4 ms, arrived together 30 ms after the first
        r.push((1000 + 4 * k) * MS, force(float(k + 1)))
    applied = [playout.wrench_at((1030 + t) * MS)[0] for t in range(0, 60)]
    assert applied[20] == 1.0 and applied[24] == 2.0 and applied[48] == 8.0  # due 1050, 1054, ..
    assert applied[19] == 0.0 and applied[23] == 1.0 and applied[47] == 7.0


def test_a_wrench_later_than_its_due_time_applies_at_once_the_latest_first():
    r = ring()
    playout = UserWrenchPlayout(r, delay_s=0.05, timeout_s=0.2)
    r.push(1000 * MS, force(1.0))
    r.push(1004 * MS, force(2.0))
    assert playout.wrench_at(1100 * MS)[0] == 2.0  # both overdue: the latest one counts
    assert len(r) == 0


def test_no_delay_applies_on_arrival():
    r = ring()
    playout = UserWrenchPlayout(r, delay_s=0.0, timeout_s=0.2)
    r.push(1000 * MS, force(4.0))
    assert playout.wrench_at(1000 * MS)[0] == 4.0


@pytest.mark.parametrize(("delay", "timeout", "named"), [
    (-0.01, 0.2, "user wrench delay must be >= 0 s, got -0.01"),
    (float("nan"), 0.2, "user wrench delay must be >= 0 s, got nan"),
    (0.05, 0.0, "user wrench timeout must be > 0 s, got 0.0"),
])
def test_bad_timing_is_refused_by_name(delay, timeout, named):
    with pytest.raises(ConfigError, match=named):
        UserWrenchPlayout(ring(), delay, timeout)


def test_loop_config_refuses_a_negative_delay_by_name():
    with pytest.raises(ConfigError, match=r"user_wrench_delay_s=-1.0 must be a number of seconds"):
        LoopConfig(user_wrench_delay_s=-1.0)


def felt_by_the_mock(stall_ms: int, delay_s: float = 0.05) -> np.ndarray:
    """The mock's measured force x, one per tick, for a 0.3 s push of 5 N sent at 250 Hz from
    2.1 s on, when the bridge node's executor stalled `stall_ms` at the push's start and then
    delivered what had come in all at once."""
    config = LoopConfig(backend="mock", realtime=False, user_wrench_delay_s=delay_s,
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    wall = [2_000 * MS]
    loop = ControlLoop(config, MockPanda(config.mock), channels, wall_ns=lambda: wall[0])
    sent = [(2_100 + 4 * k) * MS for k in range(75)]
    arrival = [max(t, (2_100 + stall_ms) * MS) for t in sent]
    felt = []
    k = 0
    for _ in range(600):
        while k < len(sent) and arrival[k] <= wall[0]:
            channels.user_wrench.push(sent[k], force(5.0))
            k += 1
        loop.tick()
        felt.append(loop.state.wrench_ext_base[0])
        wall[0] += MS
    assert loop.state.error is None
    return np.array(felt)


def test_a_node_stall_shorter_than_the_delay_does_not_change_what_the_robot_feels():
    undisturbed, stalled = felt_by_the_mock(0), felt_by_the_mock(30)
    assert np.ptp(undisturbed) > 4.0  # the 5 N push was felt
    np.testing.assert_array_equal(stalled, undisturbed)


def test_applied_on_arrival_the_same_stall_cuts_the_push():
    """What the delay is for (and that the comparison above can fail)."""
    undisturbed, stalled = felt_by_the_mock(0, delay_s=0.0), felt_by_the_mock(30, delay_s=0.0)
    assert np.ptp(undisturbed) > 4.0
    assert np.abs(stalled - undisturbed).max() > 4.0


def test_arrivals_count_the_wrenches_that_came_after_they_were_due():
    arrivals = UserWrenchArrivals(delay_s=0.05)
    arrivals.add(1000 * MS, 1010 * MS)  # 10 ms in transit: in time
    arrivals.add(1000 * MS, 1050 * MS)  # exactly due: in time
    arrivals.add(1000 * MS, 1062 * MS)  # 12 ms late
    arrivals.add(2000 * MS, 2057 * MS)  # 7 ms late
    assert (arrivals.received, arrivals.late) == (4, 2)
    assert arrivals.worst_late_s == pytest.approx(0.012)
    assert arrivals.summary() == ("user wrenches: 4 received, 2 after they were due "
                                  "(sent + 50 ms; worst 12.0 ms late); transit p50 50.1 ms, "
                                  "p99 62.1 ms")  # upper edges of the 0.1 ms bins


def test_arrival_transit_quantiles_come_from_the_histogram():
    arrivals = UserWrenchArrivals(delay_s=0.05)
    assert arrivals.transit_quantile_s(0.5) is None
    for transit_ms in range(1, 101):  # 1 .. 100 ms
        arrivals.add(0, transit_ms * MS)
    arrivals.add(0, 5000 * MS)  # beyond the histogram: counted in its last bin
    assert arrivals.transit_quantile_s(0.5) == pytest.approx(0.0511)
    assert arrivals.transit_quantile_s(0.99) == pytest.approx(0.1001)
    assert arrivals.transit_quantile_s(1.0) == pytest.approx(1.0)


def test_arrivals_refuse_a_negative_delay():
    with pytest.raises(ConfigError, match="user wrench delay"):
        UserWrenchArrivals(delay_s=-0.01)
