from __future__ import annotations

import pytest

from exucobot_vr.errors import VrConfigError
from exucobot_vr.scene.log_throttle import LogThrottle, deadline_miss_is_logged

S = 1_000_000_000


def test_the_first_line_passes_and_repeats_pass_once_per_period() -> None:
    throttle = LogThrottle(5 * S)
    assert throttle.allow(100 * S)
    assert not throttle.allow(100 * S + 1)
    assert not throttle.allow(105 * S - 1)
    assert throttle.allow(105 * S)
    assert not throttle.allow(109 * S)


def test_a_negative_throttle_period_is_refused_by_name() -> None:
    with pytest.raises(VrConfigError, match=r"period_ns=-1 must be a whole number of ns >= 0"):
        LogThrottle(-1)


def test_deadline_misses_are_logged_for_the_first_three_then_every_hundredth() -> None:
    logged = [total for total in range(1, 302) if deadline_miss_is_logged(total, 1)]
    assert logged == [1, 2, 3, 100, 200, 300]
    assert not deadline_miss_is_logged(2, 0)  # an event without a new miss
