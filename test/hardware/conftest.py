"""Fixtures of the hardware-backend tests: a franky-sim process of its own per test."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from exucobot_bridge.harness.franky_sim_server import FrankySim, loopback_address

_counter = [0]


@pytest.fixture
def franky_sim(tmp_path: Path) -> Iterator[FrankySim]:
    """franky-sim (MuJoCo, headless) on a loopback address of this test's own; killed after."""
    _counter[0] += 1
    sim = FrankySim(loopback_address(os.getpid() * 16 + _counter[0]), tmp_path / "franky-sim.log")
    with sim:
        yield sim
