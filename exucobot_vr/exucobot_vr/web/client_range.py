"""ClientRange: which client addresses the web viewer serves (CIDR networks)."""

from __future__ import annotations

import ipaddress
from collections.abc import Sequence
from dataclasses import dataclass

from exucobot_vr.errors import VrConfigError

Network = ipaddress.IPv4Network | ipaddress.IPv6Network


@dataclass(frozen=True)
class ClientRange:
    """Allowed client networks, e.g. ``("127.0.0.0/8", "::1/128")``.

    Raises VrConfigError naming an entry that is not a network.
    """

    networks: tuple[Network, ...]

    @classmethod
    def parse(cls, entries: Sequence[str], name: str = "web.allowed_clients") -> ClientRange:
        networks: list[Network] = []
        for entry in entries:
            try:
                networks.append(ipaddress.ip_network(entry.strip(), strict=False))
            except ValueError as exc:
                raise VrConfigError(f"{name}: {entry!r} is not an address or network "
                                    "(e.g. 127.0.0.0/8, 192.168.10.0/24, ::1/128)") from exc
        if not networks:
            raise VrConfigError(f"{name} is empty: no client could connect; give at least one "
                                "network, e.g. 127.0.0.0/8")
        return cls(tuple(networks))

    def allows(self, address: str) -> bool:
        """True if ``address`` (IPv4 or IPv6 text, an IPv4-mapped IPv6 address included) lies
        in one of the networks; an unparsable address is not allowed."""
        try:
            ip = ipaddress.ip_address(address.split("%", 1)[0])
        except ValueError:
            return False
        if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
            ip = ip.ipv4_mapped
        return any(ip.version == n.version and ip in n for n in self.networks)

    def describe(self) -> str:
        return ", ".join(str(n) for n in self.networks)
