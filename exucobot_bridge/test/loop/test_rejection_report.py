"""loop/rejection_report.py: rejected reference samples become rate-limited log lines."""

from __future__ import annotations

import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.loop.rejection_report import RejectionReport


def test_a_rise_is_one_line_with_the_count_the_reason_and_the_total() -> None:
    report = RejectionReport()
    assert report.take(0, "", 0.0) is None
    assert report.take(3, "position jump 0.2 m", 0.1) == (
        "reference samples rejected: 3 since the last report, last because position jump "
        "0.2 m; 3 in total")
    assert report.take(3, "position jump 0.2 m", 0.2) is None  # nothing new


def test_a_steady_stream_of_bad_samples_is_one_line_a_second_counting_all() -> None:
    report = RejectionReport(min_interval_s=1.0)
    lines = [report.take(n, "NaN in position", n * 0.1) for n in range(1, 31)]  # 3 s
    said = [line for line in lines if line is not None]
    assert len(said) == 3
    assert said[1].startswith("reference samples rejected: 10 since the last report")
    assert said[-1].endswith("21 in total")


def test_another_reason_is_said_at_once() -> None:
    report = RejectionReport(min_interval_s=1.0)
    assert report.take(1, "NaN in position", 0.0) is not None
    line = report.take(2, "outside the workspace", 0.1)
    assert line is not None and "outside the workspace" in line and "2 in total" in line


def test_a_negative_interval_is_refused_by_name() -> None:
    with pytest.raises(ConfigError, match="rejection report interval"):
        RejectionReport(min_interval_s=-1.0)
