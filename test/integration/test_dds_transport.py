"""A node on the project's transport (nodes/dds_transport.py), judged on the process itself:
its DDS sockets are bound to loopback (another host can neither discover nor reach it: the
two-namespace test feeds it from one) and it maps no Fast DDS shared memory (a SIGKILLed peer's
segments and port locks stalled the survivors' topics)."""

from __future__ import annotations

import ipaddress
import os
import socket
from pathlib import Path

import pytest
from geometry_msgs.msg import PoseStamped

from exucobot_bridge.harness.processes import Observer, start_node

pytestmark = [pytest.mark.dds, pytest.mark.beside_sessions]

START_S = 300.0
"""How long the bridge may take to start: a wait, not a verdict."""


def _udp_addresses(pid: int) -> list[str]:
    """Local IPv4 addresses of the UDP sockets process `pid` holds (/proc/<pid>/net/udp by
    the inodes of its descriptors)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    addresses = []
    for line in Path(f"/proc/{pid}/net/udp").read_text().splitlines()[1:]:
        fields = line.split()
        if fields[9] in inodes:
            ip_hex = fields[1].split(":")[0]
            addresses.append(socket.inet_ntoa(bytes.fromhex(ip_hex)[::-1]))
    return addresses


def test_the_bridge_listens_on_loopback_only_and_maps_no_shared_memory(tmp_path):
    observer = Observer({"/franka/ee_pose": PoseStamped})
    bridge = start_node("mock_panda", tmp_path)
    try:
        observer.wait_for(lambda: len(observer.get("/franka/ee_pose")) > 0, START_S,
                          "the mock Panda's first pose")
        addresses = _udp_addresses(bridge.popen.pid)
        maps = Path(f"/proc/{bridge.popen.pid}/maps").read_text()
    finally:
        code = bridge.stop()
        observer.close()
    assert code == 0, bridge.log()[-3000:]
    unicast = [a for a in addresses if not ipaddress.IPv4Address(a).is_multicast]
    assert unicast and set(unicast) == {"127.0.0.1"}, addresses
    assert "/dev/shm/fastrtps" not in maps
    assert "Fast DDS transport: UDPv4 on 127.0.0.1" in bridge.log()
