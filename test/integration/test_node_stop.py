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

from exucobot_bridge.harness.processes import NodeProcess, start_node
from exucobot_bridge.nodes.node_main import StopRequest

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


def test_a_further_signal_while_stopping_is_reported_not_raised(stop_request, capfd):
    os.kill(os.getpid(), signal.SIGINT)
    os.kill(os.getpid(), signal.SIGTERM)  # e.g. a launcher escalating while the node closes
    for _ in range(1000):
        pass
    assert stop_request.signal_name == "SIGINT"  # the first one stops
    assert "SIGTERM: already stopping on SIGINT" in capfd.readouterr().err


@pytest.mark.dds
@pytest.mark.beside_sessions
def test_a_node_taking_typed_messages_and_stepping_exudyn_exits_0_on_every_signal(tmp_path):
    """mbs_sim converts every 1 kHz pose and 250 Hz wrench into Python messages (where rclpy's
    handler once turned a SIGINT into a RuntimeError, in vr_sync) and steps Exudyn at 200 Hz;
    SIGINT and SIGTERM land at spread-out moments. A smoke test at the process level: the
    deterministic check of the handlers is above, this shows the node stops cleanly as a whole."""
    log = tmp_path / "load.log"
    load = NodeProcess("sequenced_publisher", subprocess.Popen(
        [sys.executable, str(SUPPORT / "sequenced_publisher.py"), "--duration", "120",
         "--pose-topic", "/franka/ee_pose", "--wrench-topic", "/franka/external_wrench",
         "--frame", "panda_link0"],
        stdout=log.open("w"), stderr=subprocess.STDOUT), log)
    try:
        for round_ in range(4):
            run_dir = tmp_path / f"r{round_}"
            run_dir.mkdir()
            sim = start_node("mbs_sim", run_dir, "-p", "effort.calibration_samples:=50")
            deadline = time.monotonic() + 60.0
            while "simulation running" not in sim.log() and time.monotonic() < deadline:
                assert sim.popen.poll() is None, sim.log()
                time.sleep(0.05)
            assert "simulation running" in sim.log(), sim.log()
            time.sleep(0.2 + 0.137 * round_)  # mid-stream, a different phase each round
            sig = signal.SIGINT if round_ % 2 == 0 else signal.SIGTERM
            assert sim.stop(sig, timeout_s=30.0) == 0, sim.log()[-3000:]
            assert "Traceback" not in sim.log(), sim.log()[-3000:]
    finally:
        load.stop()
