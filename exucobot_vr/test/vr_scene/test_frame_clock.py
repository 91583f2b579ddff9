from __future__ import annotations

import pytest

from exucobot_vr.errors import VrConfigError
from exucobot_vr.scene.frame_clock import (
    Arrival,
    FrameClock,
    FrameClockConfig,
    StaleChange,
    frames_behind,
)

MS = 1_000_000
PERIOD = 10 * MS


def _clock(apply_on_arrival: bool = True, stale_after_s: float = 0.5) -> FrameClock[str]:
    return FrameClock(FrameClockConfig(PERIOD, stale_after_s, apply_on_arrival))


def _state(step: int, receive_ns: int, stamp_ns: int | None = None) -> Arrival[str]:
    stamp = receive_ns - 2 * MS if stamp_ns is None else stamp_ns
    return Arrival(step, stamp, receive_ns, stamp * 1e-9, f"state {step}")


def test_an_accepted_state_is_applied_on_arrival_and_a_late_older_one_is_not() -> None:
    clock = _clock()
    assert clock.receive(_state(10, 5 * MS)) == "state 10"
    assert clock.receive(_state(9, 6 * MS)) is None
    frame = clock.frame(8 * MS)
    assert frame.apply is None and frame.shown is not None and frame.shown.step == 10
    assert frame.age_ns == 5 * MS


def test_without_apply_on_arrival_the_next_frame_applies_the_newest_accepted_state() -> None:
    clock = _clock(apply_on_arrival=False)
    assert clock.receive(_state(10, 1 * MS)) is None
    assert clock.receive(_state(12, 2 * MS)) is None
    assert clock.receive(_state(11, 3 * MS)) is None  # reordered: older than 12, never shown
    frame = clock.frame(4 * MS)
    assert frame.apply == "state 12" and frame.shown is not None
    assert frame.shown.step == 12 and frame.shown.applied_ns == 4 * MS
    assert clock.counters.skipped_states == 1 and clock.gate_counters.out_of_order == 1
    assert clock.frame(4 * MS + PERIOD).apply is None
    assert clock.log.frames == [(4 * MS, 0, 2 * MS, 12, 0.0)]


def test_frames_follow_the_schedule_and_a_late_frame_counts_the_frames_never_drawn() -> None:
    clock = _clock()
    assert clock.next_frame_ns() is None
    assert [clock.frame(t).index for t in (3 * MS, 14 * MS, 23 * MS)] == [0, 1, 2]
    assert clock.next_frame_ns() == 33 * MS
    late = clock.frame(58 * MS)  # due 33 ms; 43 ms and 53 ms passed too
    assert (late.index, late.missed_frames) == (5, 2)
    early = clock.frame(60 * MS)  # a frame before its time takes the next place
    assert (early.index, early.missed_frames) == (6, 0)
    assert clock.counters.frames == 5 and clock.counters.missed_frames == 2


def test_stale_changes_are_reported_once_and_only_a_stale_after_live_is_a_warning() -> None:
    clock = _clock(stale_after_s=0.5)
    assert clock.frame(0).stale_change == StaleChange(True, "no MbsState yet", warn=False)
    assert clock.frame(PERIOD).stale_change is None
    clock.receive(_state(1, 15 * MS))
    assert clock.frame(2 * PERIOD).stale_change == StaleChange(False, "no MbsState for 0.0 s",
                                                               warn=False)
    assert not clock.frame(515 * MS).stale  # 0.5 s since the state: not yet
    turned = clock.frame(516 * MS)
    assert turned.stale_change == StaleChange(True, "no MbsState for 0.5 s", warn=True)
    assert clock.frame(600 * MS).stale_change is None
    clock.receive(_state(2, 605 * MS))
    live = clock.frame(610 * MS)
    assert live.stale_change is not None and not live.stale_change.stale
    assert clock.counters.stale_frames == 4 and clock.log.stale_frames == 4


def test_liveliness_lost_is_stale_in_the_next_frame_and_warned() -> None:
    clock = _clock(stale_after_s=10.0)
    clock.receive(_state(1, MS))
    clock.frame(2 * MS)
    clock.liveliness_lost()
    frame = clock.frame(2 * MS + PERIOD)
    assert frame.stale and frame.stale_change is not None and frame.stale_change.warn


def test_frames_behind_is_the_shown_states_age_less_the_link_delay_in_frames() -> None:
    assert frames_behind(50 * MS, 10 * MS, PERIOD) == 4.0
    assert frames_behind(50 * MS, 10 * MS, PERIOD, link_delay_ns=20 * MS) == 2.0
    assert frames_behind(50 * MS, 45 * MS, PERIOD, link_delay_ns=20 * MS) == -1.5


def test_the_frame_period_comes_from_vr_fps_in_whole_ns() -> None:
    assert FrameClockConfig.at_fps(60.0, 1.0).frame_period_ns == 16_666_667
    assert FrameClockConfig.at_fps(90.0, 1.0, apply_on_arrival=False).frame_period_ns == 11_111_111


@pytest.mark.parametrize(("make", "named"), [
    (lambda: FrameClockConfig(0, 1.0), r"frame_period_ns=0 must be a whole number of ns > 0"),
    (lambda: FrameClockConfig(1.5e7, 1.0), r"frame_period_ns=15000000.0 must be a whole"),
    (lambda: FrameClockConfig(PERIOD, 0.0), r"stale_after_s=0.0 must be > 0"),
    (lambda: FrameClockConfig.at_fps(0.0, 1.0), r"vr_fps=0.0 must be > 0 Hz"),
])
def test_a_bad_frame_clock_setting_is_refused_by_name(make, named: str) -> None:
    with pytest.raises(VrConfigError, match=named):
        make()
