"""The robot's command port is asked before libfranka connects, and a loop that never started
names the address it waited for (issue 13, item 8)."""

from __future__ import annotations

import socket

import pytest

from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_process import start_wait_reason
from exucobot_bridge.robot.backend import RobotConnectionError
from exucobot_bridge.robot.fci_probe import probe_fci
from exucobot_bridge.robot.franka_config import FrankaConfig


def test_a_listening_port_passes_and_a_closed_one_is_named_with_the_address():
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        port = server.getsockname()[1]
        probe_fci("127.0.0.1", "FR3", timeout_s=1.0, port=port)
    with pytest.raises(RobotConnectionError) as info:
        probe_fci("127.0.0.1", "FR3", timeout_s=1.0, port=port)  # closed now: refused
    text = str(info.value)
    assert text.startswith(f"cannot connect to the FR3 at 127.0.0.1 (franka.robot_ip): its "
                           f"command port {port}/tcp: Connection refused"), text


def test_a_real_backend_that_did_not_start_names_the_robot_address():
    config = LoopConfig(backend="panda", franka=FrankaConfig(robot_ip=" 10.0.0.7 "))
    assert start_wait_reason(config).startswith(
        ": the panda backend did not connect to franka.robot_ip='10.0.0.7'")
    assert start_wait_reason(LoopConfig(backend="mock")) == ""
