"""TimingErrors: percentiles within a bin of numpy's over the same errors, memory fixed."""

from __future__ import annotations

import numpy as np

from exucobot_bridge.analysis.timing_errors import BIN_S, TimingErrors


def test_percentiles_agree_with_numpys_within_one_bin_and_the_extreme_is_exact():
    rng = np.random.default_rng(3)
    values = np.concatenate([rng.normal(0.0008, 0.0003, 20000), [0.25, -0.02]])
    errors = TimingErrors()
    for v in values:
        errors.add(float(v))
    assert errors.count == len(values)
    for q in (50.0, 99.0):
        assert abs(errors.percentile_s(q) - np.percentile(values, q)) <= BIN_S
    assert errors.largest_s == 0.25
    assert errors.percentile_s(100.0) == 0.25  # beyond the histogram: the kept extreme


def test_memory_does_not_grow_with_the_count():
    errors = TimingErrors()
    before = errors._counts.nbytes
    for _ in range(100000):
        errors.add(0.001)
    assert errors._counts.nbytes == before and errors.percentile_s(50.0) < 0.00102
