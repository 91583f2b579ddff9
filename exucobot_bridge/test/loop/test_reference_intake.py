"""ReferenceIntake: frame check, arrival-gap maximum per status window, ring-full count; time is
passed in as monotonic seconds."""

from __future__ import annotations

import pytest

from exucobot_bridge.loop.reference_intake import ReferenceIntake


def test_a_sample_in_the_base_frame_or_without_one_goes_to_the_loop():
    intake = ReferenceIntake("panda_link0")
    assert intake.offer(1, "panda_link0", 0.0) is None
    assert intake.offer(2, "", 0.005) is None


def test_a_sample_in_another_frame_is_dropped_naming_it_and_both_frames():
    intake = ReferenceIntake("panda_link0")
    assert intake.offer(7, "world", 0.0) == (
        "reference sample 7 in frame 'world', expected 'panda_link0': dropped")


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
