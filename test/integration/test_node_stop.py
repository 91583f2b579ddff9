"""A node stops cleanly (exit 0, no traceback) on SIGINT/SIGTERM wherever the signal lands.

rclpy's own signal handler raised KeyboardInterrupt inside pybind11 calls (a message take), where
pybind11 turned it into "Unable to convert call argument" with the interrupt lost: vr_sync exited
1 in CI. run_node's handlers only record the request on the first signal.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from exucobot_bridge.nodes.node_main import StopRequest
from exucobot_bridge.runtime.processes import NodeProcess, start_node

SUPPORT = Path(__file__).resolve().parents[1] / "support"


@pytest.fixture
def stop_request():
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    request = StopRequest()
    request.install()
    yield request
    for s, handler in saved.items():
        signal.signal(s, handler)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_the_first_signal_only_records_the_request(stop_request, sig):
    os.kill(os.getpid(), sig)
    for _ in range(1000):  # Python runs the handler between bytecodes: give it some
        pass
    assert stop_request.event.is_set()
    assert stop_request.signal_name == signal.Signals(sig).name


def test_a_second_signal_raises_keyboard_interrupt(stop_request):
    os.kill(os.getpid(), signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(1000):
            pass


@pytest.mark.dds
def test_a_node_taking_1khz_messages_exits_0_on_every_sigint(tmp_path):
    """The recorder takes every message of a 1 kHz stream; signals land at spread-out moments."""
    log = tmp_path / "load.log"
    load = NodeProcess("sequenced_publisher", subprocess.Popen(
        [sys.executable, str(SUPPORT / "sequenced_publisher.py"), "--duration", "120"],
        stdout=log.open("w"), stderr=subprocess.STDOUT), log)
    try:
        for round_ in range(6):
            out = tmp_path / f"r{round_}.mcap"
            (tmp_path / f"r{round_}").mkdir()
            rec = start_node("recorder", tmp_path / f"r{round_}", "-p", f"output:={out}",
                             params_file=None)
            deadline = time.monotonic() + 60.0
            while "/load/pose" not in rec.log() and time.monotonic() < deadline:
                assert rec.popen.poll() is None, rec.log()
                time.sleep(0.05)
            time.sleep(0.3 + 0.137 * round_)  # mid-stream, a different phase each round
            sig = signal.SIGINT if round_ % 2 == 0 else signal.SIGTERM
            assert rec.stop(sig, timeout_s=30.0) == 0, rec.log()[-3000:]
            assert "Traceback" not in rec.log(), rec.log()[-3000:]
    finally:
        load.stop()
