"""UserWrenchIntake: which wrenches reach the loop and with which send time; the one-time clock
warning; the late-arrival statistics. Time is passed in as wall-clock nanoseconds."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.user_wrench_intake import (
    CLOCK_TOLERANCE_NS,
    UserWrenchArrivals,
    UserWrenchIntake,
    takes_user_wrench,
)
from exucobot_bridge.robot.franka_config import FrankaConfig

PUSH = np.array([5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
T0 = 1_800_000_000_000_000_000  # a wall-clock time, ns
MS = 1_000_000


def test_a_stamped_wrench_is_sent_at_its_stamp_without_a_warning():
    intake = UserWrenchIntake(delay_s=0.05)
    decision = intake.offer(PUSH, T0, T0 + 3 * MS)
    assert decision.send_ns == T0
    assert decision.clock_warning == "" and decision.ignored == ""


def test_a_stamp_beyond_the_tolerance_is_timed_by_arrival_with_one_warning_naming_the_offset():
    intake = UserWrenchIntake(delay_s=0.05)
    first = intake.offer(PUSH, T0 - 2_500 * MS, T0)
    assert first.send_ns == T0
    assert first.clock_warning == (
        "user wrench stamped -2.500 s off this machine's clock: applied by arrival time "
        "instead, so node stalls reach the robot (stamp the messages when they are sent, on a "
        "synced clock)")
    second = intake.offer(PUSH, T0 + 10 * MS - 2_500 * MS, T0 + 10 * MS)
    assert second.send_ns == T0 + 10 * MS and second.clock_warning == ""


def test_an_unstamped_wrench_is_timed_by_arrival_and_the_warning_says_it_has_no_stamp():
    decision = UserWrenchIntake(delay_s=0.05).offer(PUSH, 0, T0)
    assert decision.send_ns == T0
    assert decision.clock_warning.startswith("user wrench without a header stamp: applied by "
                                             "arrival time instead")


def test_a_stamp_exactly_at_the_tolerance_is_still_used():
    decision = UserWrenchIntake(delay_s=0.05).offer(PUSH, T0, T0 + CLOCK_TOLERANCE_NS)
    assert decision.send_ns == T0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_wrench_with_nan_or_inf_is_ignored_and_not_counted(bad):
    intake = UserWrenchIntake(delay_s=0.05)
    wrench = PUSH.copy()
    wrench[4] = bad
    decision = intake.offer(wrench, T0, T0)
    assert decision.send_ns is None
    assert decision.ignored == "user wrench with NaN/inf ignored"
    assert intake.arrivals.received == 0


def test_a_backend_that_takes_no_user_wrench_ignores_it_silently():
    intake = UserWrenchIntake.from_config(LoopConfig(backend="fr3"))
    decision = intake.offer(PUSH, T0, T0)
    assert decision.send_ns is None and decision.ignored == "" and decision.clock_warning == ""
    assert intake.arrivals.received == 0


def test_the_mock_and_a_simulator_with_simulated_user_wrench_take_it_a_robot_does_not():
    assert takes_user_wrench(LoopConfig(backend="mock"))
    assert not takes_user_wrench(LoopConfig(backend="fr3"))
    assert not takes_user_wrench(LoopConfig(backend="panda"))
    simulated = replace(FrankaConfig(), simulated_user_wrench=True)
    assert takes_user_wrench(LoopConfig(backend="fr3", franka=simulated))


def test_arrivals_count_the_wrenches_that_came_after_they_were_due_and_the_worst():
    intake = UserWrenchIntake(delay_s=0.05)
    intake.offer(PUSH, T0, T0 + 50 * MS)  # exactly due: on time
    intake.offer(PUSH, T0, T0 + 51 * MS)
    intake.offer(PUSH, T0, T0 + 80 * MS)
    arrivals = intake.arrivals
    assert (arrivals.received, arrivals.late) == (3, 2)
    assert arrivals.worst_late_s == pytest.approx(0.030)
    assert arrivals.summary() == ("user wrenches: 3 received, 2 after they were due (sent + 50 "
                                  "ms; worst 30.0 ms late); transit p50 51.1 ms, p99 80.1 ms")


def test_a_negative_delay_or_tolerance_is_refused_by_name():
    with pytest.raises(ConfigError, match=re.escape("user wrench delay must be >= 0 s, got -0.01")):
        UserWrenchArrivals(delay_s=-0.01)
    with pytest.raises(ConfigError, match="clock tolerance must be >= 0 ns, got -1"):
        UserWrenchIntake(delay_s=0.05, clock_tolerance_ns=-1)
