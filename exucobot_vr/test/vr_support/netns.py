"""Two network namespaces joined by a veth pair: the simulation PC and the VR PC on one machine.

Created and removed by the test (root needed); packet loss by an nftables ``numgen random``
drop rule inside a namespace (the kernel here has no netem). Everything created is removed
again, also when the test fails.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from exucobot_bridge.harness.processes import stop_process

BIN = Path(sys.prefix) / "bin"
DDS_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "EXUCOBOT_DDS_INTERFACES")
"""Not inherited into a namespace: each process there chooses its transport from `ros_env`."""
STOP_TIMEOUT_S = 15.0
"""How long a process in a namespace has to end after SIGINT before it is killed (the nodes
take well under 1 s; 60 s before, which one hanging process added to the run)."""


@dataclass(frozen=True)
class NetnsPair:
    sim_ns: str
    vr_ns: str
    sim_dev: str
    vr_dev: str
    sim_ip: str
    vr_ip: str

    def exec_args(self, ns: str, argv: list[str], env: dict[str, str]) -> list[str]:
        return ["ip", "netns", "exec", ns, "env", *[f"{k}={v}" for k, v in env.items()], *argv]

    def ros_env(self, ns: str, domain: int, link: bool = True) -> dict[str, str]:
        """The README's two-PC setup: this PC's address on the link opened to the transport
        (EXUCOBOT_DDS_INTERFACES), the other PC as a static peer. Without ``link``, the
        project's default: loopback only."""
        own, peer = (self.sim_ip, self.vr_ip) if ns == self.sim_ns else (self.vr_ip, self.sim_ip)
        env = {"ROS_DOMAIN_ID": str(domain)}
        if link:
            env |= {"EXUCOBOT_DDS_INTERFACES": own, "ROS_STATIC_PEERS": peer}
        return env

    def set_loss(self, percent: int) -> None:
        """Drop ``percent`` % of the UDP packets arriving over the veth, in both namespaces."""
        for ns, dev in ((self.sim_ns, self.sim_dev), (self.vr_ns, self.vr_dev)):
            _run(["ip", "netns", "exec", ns, "nft", "delete", "table", "inet", "exvr_loss"],
                 check=False)
            if percent <= 0:
                continue
            sample = "" if percent >= 100 else f"numgen random mod 100 < {percent} "
            rules = ("table inet exvr_loss {\n chain input {\n"
                     "  type filter hook input priority 0; policy accept;\n"
                     f'  iifname "{dev}" meta l4proto udp {sample}counter drop\n }}\n}}\n')
            _run(["ip", "netns", "exec", ns, "nft", "-f", "-"], input_text=rules)

    def dropped_packets(self) -> int:
        total = 0
        for ns in (self.sim_ns, self.vr_ns):
            out = _run(["ip", "netns", "exec", ns, "nft", "list", "table", "inet", "exvr_loss"],
                       check=False)
            for word_index, word in enumerate(out.split()):
                if word == "packets":
                    total += int(out.split()[word_index + 1])
        return total


def _run(argv: list[str], check: bool = True, input_text: str | None = None) -> str:
    result = subprocess.run(argv, capture_output=True, text=True, input=input_text, timeout=30)
    if check and result.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed ({result.returncode}): {result.stderr}")
    return result.stdout


def _skip_reason() -> str | None:
    if os.geteuid() != 0:
        return "network namespaces need root"
    for tool in ("ip", "nft"):
        if shutil.which(tool) is None:
            return f"'{tool}' is not installed (Debian iproute2 / nftables)"
    return None


@contextlib.contextmanager
def netns_pair(tag: str | None = None) -> Iterator[NetnsPair]:
    """Create sim/vr namespaces and a veth pair with 10.231.<n>.1/.2; skip where not permitted."""
    reason = _skip_reason()
    if reason:
        pytest.skip(reason)
    existing = {line.split()[0] for line in _run(["ip", "netns", "list"],
                                                 check=False).splitlines() if line.strip()}
    n = (os.getpid() % 200) + 20 if tag is None else int(tag)
    while f"exvr_sim_{n}" in existing or f"exvr_vr_{n}" in existing:
        n = 20 + (n - 19) % 200  # taken by a concurrent run: the next number
    pair = NetnsPair(f"exvr_sim_{n}", f"exvr_vr_{n}", f"exvs{n}", f"exvv{n}",
                     f"10.231.{n}.1", f"10.231.{n}.2")
    created: list[str] = []
    try:
        probe = subprocess.run(["ip", "netns", "add", pair.sim_ns], capture_output=True,
                               text=True)
        if probe.returncode != 0:
            pytest.skip(f"network namespaces are not permitted here: {probe.stderr.strip()}")
        created.append(pair.sim_ns)
        _run(["ip", "netns", "add", pair.vr_ns])
        created.append(pair.vr_ns)
        veth = subprocess.run(["ip", "link", "add", pair.sim_dev, "type", "veth", "peer", "name",
                               pair.vr_dev], capture_output=True, text=True)
        if veth.returncode != 0:
            pytest.skip(f"veth pairs are not permitted here: {veth.stderr.strip()}")
        for ns, dev, ip in ((pair.sim_ns, pair.sim_dev, pair.sim_ip),
                            (pair.vr_ns, pair.vr_dev, pair.vr_ip)):
            _run(["ip", "link", "set", dev, "netns", ns])
            _run(["ip", "-n", ns, "addr", "add", f"{ip}/24", "dev", dev])
            _run(["ip", "-n", ns, "link", "set", "lo", "up"])
            _run(["ip", "-n", ns, "link", "set", dev, "up"])
        yield pair
    finally:
        for ns in reversed(created):
            # deleting a namespace removes its veth end (and the peer) and its nft tables
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


@contextlib.contextmanager
def netns_process(pair: NetnsPair, ns: str, argv: list[str], env: dict[str, str],
                  log_path: Path) -> Iterator[subprocess.Popen[bytes]]:
    """Run ``argv`` inside ``ns`` (``ip netns exec`` execs it: the pid is the process's)."""
    log = log_path.open("w")
    full_env = {k: v for k, v in os.environ.items() if k not in DDS_VARIABLES
                and not k.startswith("ROS_")}
    popen = subprocess.Popen(pair.exec_args(ns, argv, env), stdout=log,
                             stderr=subprocess.STDOUT, env=full_env)
    try:
        yield popen
    finally:
        code = stop_process(popen, timeout_s=STOP_TIMEOUT_S)
        if code == -signal.SIGKILL:  # said, so that a hang is seen rather than only slow
            print(f"{log_path.stem} did not end within {STOP_TIMEOUT_S:g} s of SIGINT: killed",
                  flush=True)
        log.close()
