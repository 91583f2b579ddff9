"""Fixtures of the hardware-backend tests: a franky-sim process of its own per test."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from exucobot_bridge.harness.franky_sim_server import FrankySim, next_loopback_address


@pytest.fixture
def franky_sim(tmp_path: Path) -> Iterator[FrankySim]:
    """franky-sim (MuJoCo, headless, realtime pacing) on a loopback address of this test's own;
    stopped after."""
    with FrankySim(next_loopback_address(), tmp_path / "franky-sim.log") as sim:
        yield sim
