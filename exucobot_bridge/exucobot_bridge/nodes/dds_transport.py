"""The project's Fast DDS transport: UDPv4 on loopback only, unless a link is configured.

Why not Fast DDS's default transports (shared memory + UDPv4 on every interface):

* shared memory: a SIGKILLed peer leaves its segments and port locks in /dev/shm, and the
  surviving processes' topics stalled for 1-2 s after such a kill (issue 13), and for good in
  later runs once a few hundred stale files had piled up; UDP on loopback has no such state;
* every interface: `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` limits where discovery is
  announced, not who may connect -- the participants listen on 0.0.0.0, and a host on the link
  that names this PC as its static peer was matched and fed the bridge reference samples. With
  an interface allowlist of 127.0.0.1 the sockets are bound to loopback: another host can
  neither discover nor reach any participant.

The two-PC setup (exucobot_vr/README.md) opens exactly its link: `EXUCOBOT_DDS_INTERFACES` names
this PC's address(es) on it, and `ROS_STATIC_PEERS` the other PC, which becomes an initial peer.

A user who gives their own `FASTRTPS_DEFAULT_PROFILES_FILE` (Fast DDS 2.x's variable) keeps it,
with their `ROS_AUTOMATIC_DISCOVERY_RANGE`: nothing here is applied then. rmw_fastrtps replaces
the profile's transports when `ROS_AUTOMATIC_DISCOVERY_RANGE` is LOCALHOST (it was seen to
create shared-memory ports with the profile loaded), so with the project's profile the range is
SYSTEM_DEFAULT: the profile alone decides.
"""

from __future__ import annotations

import hashlib
import ipaddress
import os
import socket
from collections.abc import MutableMapping
from dataclasses import dataclass
from html import escape  # XML-safe (&, <, >, quotes); xml.sax.saxutils imports urllib
from pathlib import Path

from exucobot_bridge.errors import ConfigError

PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
INTERFACES_VARIABLE = "EXUCOBOT_DDS_INTERFACES"
RANGE_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
PEERS_VARIABLE = "ROS_STATIC_PEERS"
LOOPBACK = "127.0.0.1"
MAX_INITIAL_PEERS_RANGE = 32
"""Participants per host and domain reached by the initial announcements (Fast DDS: 4): a test
session runs up to 10 participants in one domain, e.g. four mirrors beside the simulation."""
ANNOUNCEMENT_PERIOD_NS = 500_000_000
"""How often a participant announces itself (SPDP), ns (Fast DDS: 3 s). Discovery here is
unicast to the initial peers, no multicast: a participant that missed the first exchange with
one started after it (seen in about half of the starts of a node beside an observer) met it
only at its next periodic announcement, up to 3 s later -- a recorder or an observer then
missed the first seconds of a stream. 0.5 s bounds that wait; the cost is one small datagram
per peer port every 0.5 s."""


@dataclass(frozen=True)
class TransportChoice:
    """What `use_project_transport` did: the profile file (None: the user's own is kept) and
    the addresses its sockets are bound to."""

    profile_path: Path | None
    interfaces: tuple[str, ...]
    peers: tuple[str, ...]

    def describe(self) -> str:
        if self.profile_path is None:
            return "Fast DDS transport from the user's FASTRTPS_DEFAULT_PROFILES_FILE"
        peers = f", initial peers {', '.join(self.peers)}" if self.peers else ""
        return f"Fast DDS transport: UDPv4 on {', '.join(self.interfaces)}{peers}"


def _ipv4_list(variable: str, text: str) -> tuple[str, ...]:
    items = tuple(item.strip() for item in text.replace(";", ",").split(",") if item.strip())
    for item in items:
        try:
            ipaddress.IPv4Address(item)
        except ValueError:
            raise ConfigError(f"{variable}={text!r}: {item!r} is not an IPv4 address "
                              "(give addresses, e.g. 192.168.10.1; names are not resolved)"
                              ) from None
    return items


def _check_local(address: str) -> None:
    """An allowlisted address must be one of this machine's: Fast DDS would silently open
    nothing on it, and the link would stay closed without a word."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind((address, 0))
        except OSError as exc:
            raise ConfigError(f"{INTERFACES_VARIABLE}: {address} is not an address of this "
                              f"machine ({exc.strerror}); name this PC's address on the link "
                              "to the other PC") from None


def profile_xml(interfaces: tuple[str, ...], peers: tuple[str, ...]) -> str:
    """A Fast DDS 2.x profile: the default participant uses only a UDPv4 transport bound to
    `interfaces`, announcing itself to loopback and `peers`."""
    allow = "".join(f"<address>{escape(a)}</address>" for a in interfaces)
    initial = "".join(
        f"<locator><udpv4><address>{escape(a)}</address></udpv4></locator>"
        for a in (LOOPBACK, *peers))
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- written by exucobot_bridge.nodes.dds_transport: UDPv4 only, bound to the allowlist -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>exucobot_udpv4</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>{allow}</interfaceWhiteList>
      <maxInitialPeersRange>{MAX_INITIAL_PEERS_RANGE}</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="exucobot_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec><nanosec>{ANNOUNCEMENT_PERIOD_NS}</nanosec>
          </leaseAnnouncement>
        </discovery_config>
        <initialPeersList>{initial}</initialPeersList>
      </builtin>
      <userTransports><transport_id>exucobot_udpv4</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
"""


def _cache_dir(environ: MutableMapping[str, str]) -> Path:
    base = environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "exucobot"


def use_project_transport(environ: MutableMapping[str, str] | None = None) -> TransportChoice:
    """Select the project's transport in `environ` (default: this process's environment)
    before rclpy is initialised; see the module docstring. Raises ConfigError naming a bad
    `EXUCOBOT_DDS_INTERFACES` or `ROS_STATIC_PEERS` entry, or a range that the profile would
    contradict."""
    env = os.environ if environ is None else environ
    given = env.get(PROFILES_VARIABLE)
    # a profile of ours (a parent process chose it) is chosen again: this process may be in
    # another network namespace, with other interfaces
    if given and Path(given).parent != _cache_dir(env):
        return TransportChoice(None, (), ())
    extra = _ipv4_list(INTERFACES_VARIABLE, env.get(INTERFACES_VARIABLE, ""))
    for address in extra:
        _check_local(address)
    peers = _ipv4_list(PEERS_VARIABLE, env.get(PEERS_VARIABLE, ""))
    if peers and not extra:
        raise ConfigError(
            f"{PEERS_VARIABLE}={env[PEERS_VARIABLE]!r} names another PC, but the transport "
            f"accepts loopback only: set {INTERFACES_VARIABLE} to this PC's address on the link "
            "(exucobot_vr/README.md, two-PC setup)")
    requested = env.get(RANGE_VARIABLE, "")
    if requested == "SUBNET" and not extra:
        raise ConfigError(
            f"{RANGE_VARIABLE}=SUBNET, but the transport accepts loopback only: set "
            f"{INTERFACES_VARIABLE} to this PC's address on the link (or give your own "
            f"{PROFILES_VARIABLE})")
    if requested not in ("", "LOCALHOST", "SUBNET", "SYSTEM_DEFAULT"):
        raise ConfigError(f"{RANGE_VARIABLE}={requested!r}: exucobot's transport takes "
                          "LOCALHOST, SUBNET (with a link) or SYSTEM_DEFAULT")
    interfaces = (LOOPBACK, *extra)
    text = profile_xml(interfaces, peers)
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    path = _cache_dir(env) / f"fastdds_{digest}.xml"
    if not path.is_file() or path.read_text() != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(text)
        tmp.replace(path)
    env[PROFILES_VARIABLE] = str(path)
    env[RANGE_VARIABLE] = "SYSTEM_DEFAULT"
    return TransportChoice(path, interfaces, peers)
