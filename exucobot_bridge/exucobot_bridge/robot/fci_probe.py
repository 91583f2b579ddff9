"""Is a Franka's command port answering? Asked before libfranka connects.

libfranka's own connect to an address that does not answer (an unroutable or mistyped
`franka.robot_ip`) kept the loop process on a full core for the whole wait and ended only in
the node's start timeout, which did not name the address. A plain TCP connect to the robot's
command port blocks without CPU and fails within `timeout_s`, naming address and port; a
robot that answers is then connected to by libfranka as before.
"""

from __future__ import annotations

import socket

from exucobot_bridge.robot.backend import RobotConnectionError

FCI_COMMAND_PORT = 1337
"""libfranka's TCP command port on the robot (and on franky-sim)."""
PROBE_TIMEOUT_S = 5.0


def probe_fci(ip: str, robot: str, timeout_s: float = PROBE_TIMEOUT_S,
              port: int = FCI_COMMAND_PORT) -> None:
    """Return when `ip`:`port` accepts a TCP connection; else raise RobotConnectionError."""
    try:
        with socket.create_connection((ip, port), timeout=timeout_s):
            return
    except TimeoutError:
        why = f"no answer within {timeout_s:.0f} s"
    except OSError as exc:
        why = exc.strerror or type(exc).__name__
    raise RobotConnectionError(
        f"cannot connect to the {robot} at {ip} (franka.robot_ip): its command port "
        f"{port}/tcp: {why}; is the robot on and reachable from this PC, its FCI activated, "
        "the address right?")
