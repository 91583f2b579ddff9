"""ReferenceIntake: frame check, stream choice (a restarted simulation is followed, a second
concurrent one refused), arrival-gap maximum per status window, ring-full count; time is passed
in as monotonic seconds."""

from __future__ import annotations

import pytest

from exucobot_bridge.loop.reference_intake import QUIET_S, IntakeDecision, ReferenceIntake


def test_a_sample_in_the_base_frame_or_without_one_goes_to_the_loop():
    intake = ReferenceIntake("panda_link0")
    assert intake.offer(1, "panda_link0", 0.0) == IntakeDecision(True)
    assert intake.offer(2, "", 0.005) == IntakeDecision(True)


def test_a_sample_in_another_frame_is_dropped_naming_it_and_both_frames():
    intake = ReferenceIntake("panda_link0")
    assert intake.offer(7, "world", 0.0) == IntakeDecision(False, log=(
        "reference sample 7 in frame 'world', expected 'panda_link0': dropped"))


def test_the_window_reports_its_largest_arrival_gap_then_starts_over():
    intake = ReferenceIntake("panda_link0")
    assert intake.take_arrival_gap_max_s() == 0.0  # no arrivals yet
    for t in (1.000, 1.005, 1.045, 1.050):
        intake.offer(0, "", t)
    assert intake.take_arrival_gap_max_s() == pytest.approx(0.040)
    intake.offer(0, "", 1.060)  # the gap across the window's end counts in the new window
    assert intake.take_arrival_gap_max_s() == pytest.approx(0.010)
    assert intake.take_arrival_gap_max_s() == 0.0


def test_a_dropped_sample_still_counts_as_an_arrival_for_the_gap():
    intake = ReferenceIntake("panda_link0")
    intake.offer(1, "", 0.0)
    intake.offer(2, "world", 0.030)
    intake.offer(3, "", 0.035)
    assert intake.take_arrival_gap_max_s() == pytest.approx(0.030)


def test_samples_the_ring_refused_are_counted_from_the_start():
    intake = ReferenceIntake("panda_link0")
    intake.refused_by_ring()
    intake.take_arrival_gap_max_s()
    intake.refused_by_ring()
    assert intake.ring_full == 2


A, B = 0xA1, 0xB2


def _stream(intake: ReferenceIntake, stream: int, first: int, count: int, t0_s: float,
            ) -> list[IntakeDecision]:
    return [intake.offer(first + i, "", t0_s + 0.005 * i, stream) for i in range(count)]


def test_a_restarted_simulation_is_followed_after_the_old_stream_went_quiet():
    intake = ReferenceIntake("panda_link0")
    assert all(d == IntakeDecision(True) for d in _stream(intake, A, 1, 600, 0.0))  # 3 s
    # killed at 3 s; the new run starts 4 s later, its sequence from 1 again
    first, *rest = _stream(intake, B, 1, 10, 7.0)
    assert first.accept and first.resync and first.level == "info"
    assert first.log == ("new reference stream stream 00000000000000b2 from sample 1 (stream "
                         "00000000000000a1 has been quiet for 4.0 s): the robot comes to rest "
                         "and re-synchronises to it")
    assert all(d == IntakeDecision(True) for d in rest)
    assert intake.streams == 2


def test_a_second_simulation_publishing_at_the_same_time_is_refused_by_name():
    intake = ReferenceIntake("panda_link0")
    _stream(intake, A, 1, 100, 0.0)
    for i in range(20):  # interleaved with A's samples: A stays live
        assert intake.offer(101 + i, "", 0.5 + 0.005 * i, A).accept
        second = intake.offer(1 + i, "", 0.5 + 0.005 * i + 0.001, B)
        assert not second.accept and not second.resync
    assert second.log is not None and second.log.startswith(
        "a second reference stream (stream 00000000000000b2, sample 20) while stream "
        "00000000000000a1 is live: refused")
    assert intake.refused_other_stream == 20


def test_a_stream_quiet_for_less_than_the_quiet_time_is_not_replaced():
    intake = ReferenceIntake("panda_link0")
    _stream(intake, A, 1, 10, 0.0)
    assert not intake.offer(1, "", 0.045 + QUIET_S * 0.9, B).accept
    assert intake.offer(1, "", 0.045 + QUIET_S, B).resync


def test_without_stream_ids_a_sequence_that_starts_again_after_a_pause_is_a_restart():
    intake = ReferenceIntake("panda_link0")
    _stream(intake, 0, 1, 600, 0.0)
    assert not intake.offer(500, "", 3.0, 0).resync  # a late sample, not a restart
    restart = intake.offer(1, "", 3.0 + QUIET_S, 0)
    assert restart.resync and "its sequence started again (600 -> 1)" in (restart.log or "")
