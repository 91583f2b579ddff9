from __future__ import annotations

import pytest

from exucobot_vr.errors import VrConfigError
from exucobot_vr.scene.state_gate import RESTART_STEPS, StateGate

MS = 1_000_000


def test_stale_before_the_first_state_and_live_after_it() -> None:
    gate = StateGate(stale_after_s=0.5)
    assert gate.is_stale(0)
    assert gate.offer(100, 10 * MS)
    assert not gate.is_stale(20 * MS)


def test_an_older_or_repeated_step_is_never_shown() -> None:
    gate = StateGate(stale_after_s=0.5)
    assert gate.offer(100, 0)
    assert not gate.offer(100, MS)
    assert not gate.offer(83, 2 * MS)
    assert gate.offer(117, 3 * MS)
    assert gate.counters.out_of_order == 2 and gate.counters.accepted == 2


def test_a_restarted_simulation_is_followed() -> None:
    gate = StateGate(stale_after_s=0.5)
    gate.offer(RESTART_STEPS + 5000, 0)
    assert gate.offer(17, MS)
    assert gate.counters.restarts == 1


def test_no_state_for_longer_than_the_lease_is_stale_and_the_next_state_recovers() -> None:
    gate = StateGate(stale_after_s=0.5)
    gate.offer(1, 0)
    assert not gate.is_stale(500 * MS)
    assert gate.is_stale(501 * MS)
    assert gate.is_stale(2000 * MS)
    assert gate.counters.stale_episodes == 1
    assert gate.offer(2, 2001 * MS)
    assert not gate.is_stale(2002 * MS)


def test_liveliness_lost_is_stale_at_once() -> None:
    gate = StateGate(stale_after_s=10.0)
    gate.offer(1, 0)
    gate.liveliness_lost()
    assert gate.is_stale(MS)
    gate.offer(2, 2 * MS)
    assert not gate.is_stale(3 * MS)


def test_a_non_positive_stale_time_is_refused() -> None:
    with pytest.raises(VrConfigError, match="stale_after_s"):
        StateGate(stale_after_s=0.0)


def test_after_the_writer_died_a_short_first_run_restarting_is_followed() -> None:
    gate = StateGate(stale_after_s=1.0)
    assert gate.offer(500, 0)  # the first simulation ran only 500 steps
    assert not gate.offer(400, 1)  # a late state of that run: never shown
    gate.liveliness_lost()  # its lease expired: the writer is gone
    assert gate.offer(3, 2)  # the restarted simulation's first state
    assert gate.counters.restarts == 1
    assert not gate.offer(2, 3)  # and within the new run, order holds again


A, B = 0xA1, 0xB2


def test_a_new_run_is_a_restart_once_the_followed_one_is_stale_whatever_its_step() -> None:
    gate = StateGate(stale_after_s=0.5)
    assert gate.offer(90_000, 0, A)
    assert gate.offer(90_017, 10 * MS, A)
    # the restarted run is already past the first one's last step: told by its run, not its step
    assert gate.offer(95_000, 600 * MS, B)
    assert gate.counters.restarts == 1
    assert not gate.offer(94_000, 601 * MS, B)  # within the new run, order holds again
    assert gate.counters.out_of_order == 1


def test_a_second_run_publishing_while_the_followed_one_is_live_is_refused() -> None:
    gate = StateGate(stale_after_s=0.5)
    for i in range(10):
        assert gate.offer(1000 + 17 * i, i * 10 * MS, A)
        assert not gate.offer(17 * i, i * 10 * MS + 1, B)
    assert gate.counters.other_stream == 10 and gate.counters.restarts == 0
    gate.liveliness_lost()  # the followed writer died: the other run takes over at once
    assert gate.offer(500, 100 * MS, B) and gate.counters.restarts == 1
