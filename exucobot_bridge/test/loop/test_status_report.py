"""The status window's loop-period statistics from two readings of the loop's cumulative
histogram (10 µs bins), as the frozen value the node copies into StreamerStatus."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.status_report import (
    OVERRUN_S,
    STATUS_HIST_BIN_S,
    LoopPeriodWindows,
    loop_period_window,
)


def counts(periods_s: list[float]) -> np.ndarray:
    hist = np.zeros(L.HIST_BINS, dtype=np.int64)
    for p in periods_s:
        hist[min(int(p / L.HIST_BIN_S), L.HIST_BINS - 1)] += 1
    return hist


def centre(period_s: float) -> float:
    return (int(period_s / L.HIST_BIN_S) + 0.5) * L.HIST_BIN_S


def test_a_window_of_1_ms_periods_with_one_3_ms_overrun():
    periods = [0.001] * 99 + [0.003]
    window = loop_period_window(counts(periods))
    assert window.periods == 100
    assert window.mean_s == pytest.approx((99 * centre(0.001) + centre(0.003)) / 100)
    assert window.p99_s == pytest.approx(centre(0.001))
    assert window.max_s == pytest.approx(centre(0.003))
    assert window.overruns == 1


def test_a_period_of_exactly_the_overrun_threshold_counts_as_an_overrun():
    assert loop_period_window(counts([0.001, OVERRUN_S])).overruns == 1
    assert loop_period_window(counts([0.001, OVERRUN_S - L.HIST_BIN_S])).overruns == 0


def test_the_histogram_is_coarsened_to_0_1_ms_bins_keeping_every_period():
    window = loop_period_window(counts([0.00101, 0.00109, 0.00111, 0.025]))
    assert window.histogram_bin_s == STATUS_HIST_BIN_S
    assert len(window.histogram) == round(L.HIST_BINS * L.HIST_BIN_S / STATUS_HIST_BIN_S)
    assert window.histogram[10] == 2 and window.histogram[11] == 1
    assert window.histogram[-1] == 1  # the last bin collects everything longer
    assert sum(window.histogram) == 4


def test_an_empty_window_reports_zeros_and_an_empty_histogram():
    window = loop_period_window(np.zeros(L.HIST_BINS, dtype=np.int64))
    assert (window.periods, window.mean_s, window.p99_s, window.max_s, window.overruns) == (
        0, 0.0, 0.0, 0.0, 0)
    assert sum(window.histogram) == 0


def test_successive_readings_give_each_window_only_its_own_periods():
    first = counts([0.001] * 10)
    windows = LoopPeriodWindows(first)
    second = first + counts([0.002] * 5)
    assert windows.take(second).periods == 5
    assert windows.take(second).periods == 0
    third = second + counts([0.004])
    assert windows.take(third).max_s == pytest.approx(centre(0.004))


def test_the_window_is_immutable_and_refuses_a_histogram_of_the_wrong_shape():
    window = loop_period_window(counts([0.001]))
    with pytest.raises(dataclasses.FrozenInstanceError):
        window.periods = 3  # type: ignore[misc]
    with pytest.raises(ValueError, match=r"shape \(10,\), expected \(2000,\)"):
        loop_period_window(np.zeros(10))
