from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from exucobot_vr.web.latest_slot import LatestSlot
from exucobot_vr.web.message_budget import MessageBudget


def test_a_client_that_has_not_taken_its_frame_gets_the_newest_and_the_rest_are_counted() -> None:
    slot: LatestSlot[int] = LatestSlot()
    for frame in (1, 2, 3):
        slot.offer(frame)
    assert slot.take() == 3 and slot.take() is None
    assert (slot.offered, slot.taken, slot.dropped) == (3, 1, 2)


@given(st.lists(st.booleans(), max_size=200))
def test_every_offered_frame_is_either_taken_once_or_counted_as_dropped(takes: list[bool]) -> None:
    slot: LatestSlot[int] = LatestSlot()
    taken = []
    for i, take in enumerate(takes):
        slot.offer(i)
        if take:
            value = slot.take()
            assert value == i  # never an older frame than the newest
            taken.append(value)
    last = slot.take()
    if last is not None:
        taken.append(last)
    assert len(taken) + slot.dropped == len(takes) == slot.offered
    assert taken == sorted(set(taken))


def test_a_client_within_its_message_rate_is_never_over_budget() -> None:
    budget = MessageBudget(rate_per_s=60.0, burst=60.0)
    assert all(budget.spend(i * 1_000_000_000 // 60) for i in range(600))  # 10 s at 60/s


def test_a_client_sending_faster_than_its_rate_runs_out_after_the_burst() -> None:
    budget = MessageBudget(rate_per_s=60.0, burst=60.0)
    results = [budget.spend(i * 1_000_000) for i in range(200)]  # 1000 messages/s
    assert all(results[:60]) and not all(results)
