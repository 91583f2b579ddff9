"""A fault in a callback at run time is a crash: logged with its traceback, the node closed as on
a stop (franka_bridge ramps the robot to rest), exit 1. Bad configuration in the constructor
stays "refusing to start", exit 2, no traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.dds, pytest.mark.beside_sessions]

FAULTY_NODE = '''
import sys
from rclpy.node import Node
from exucobot_bridge.nodes.node_main import run_node

class Faulty(Node):
    def __init__(self):
        super().__init__("faulty")
        if sys.argv[1] == "constructor":
            raise ValueError("parameter gain=-1 must be > 0")
        self.create_timer(0.1, self._tick)

    def _tick(self):
        raise ValueError("boom in a timer callback")

    def close(self):
        print("faulty: close() ran", flush=True)

raise SystemExit(run_node(Faulty, sys.argv[:1]))
'''

FAULTY_BRIDGE = '''
import time
from exucobot_bridge.nodes.franka_bridge import FrankaBridge
from exucobot_bridge.nodes.node_main import run_node

class FaultyBridge(FrankaBridge):
    """The mock bridge whose status publication fails once the loop has run for a second."""

    def _publish_status(self):
        if time.monotonic() - self._started_s > 1.0:
            raise RuntimeError("injected fault in the status callback")
        super()._publish_status()

def make():
    bridge = FaultyBridge(force_backend="mock")
    bridge._started_s = time.monotonic()
    return bridge

if __name__ == "__main__":  # the loop process is spawned: it imports this file
    raise SystemExit(run_node(make))
'''


def run_script(tmp_path: Path, source: str, *args: str) -> tuple[int, str]:
    script = tmp_path / "node.py"
    script.write_text(source)
    done = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True,
                          timeout=120)
    return done.returncode, done.stdout + done.stderr


def test_a_callback_that_raises_is_logged_as_a_crash_with_its_traceback_and_exits_1(tmp_path):
    code, log = run_script(tmp_path, FAULTY_NODE, "callback")
    assert code == 1, log
    assert "crashed: ValueError raised in a callback" in log, log
    assert "Traceback (most recent call last)" in log and "in _tick" in log, log
    assert "ValueError: boom in a timer callback" in log, log
    assert "faulty: close() ran" in log, log
    assert "refusing to start" not in log, log


def test_a_constructor_refusing_its_config_exits_2_without_a_traceback(tmp_path):
    code, log = run_script(tmp_path, FAULTY_NODE, "constructor")
    assert code == 2, log
    assert "refusing to start: parameter gain=-1 must be > 0" in log, log
    assert "Traceback" not in log and "crashed" not in log, log


def test_a_bridge_crashing_in_a_callback_still_ramps_the_robot_to_rest(tmp_path):
    code, log = run_script(tmp_path, FAULTY_BRIDGE)
    assert code == 1, log
    assert "crashed: RuntimeError raised in a callback" in log, log
    assert "RuntimeError: injected fault in the status callback" in log, log
    assert ("control loop stopped: motion finished (ramped to rest, motion_finished sent)"
            in log), log
