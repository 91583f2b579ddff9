from __future__ import annotations

import pytest

from exucobot_vr.errors import VrConfigError
from exucobot_vr.web.client_range import ClientRange

LOOPBACK = ClientRange.parse(["127.0.0.0/8", "::1/128"])


@pytest.mark.parametrize("address", ["127.0.0.1", "127.3.2.1", "::1", "::ffff:127.0.0.1"])
def test_loopback_clients_are_allowed_by_the_default_range(address: str) -> None:
    assert LOOPBACK.allows(address)


@pytest.mark.parametrize("address", ["192.168.10.7", "10.0.0.1", "::ffff:192.168.1.2",
                                     "fe80::1", "not an address", ""])
def test_other_clients_and_unparsable_addresses_are_not_allowed(address: str) -> None:
    assert not LOOPBACK.allows(address)


def test_a_lan_range_allows_its_headset_and_nothing_else() -> None:
    lan = ClientRange.parse(["192.168.10.0/24"])
    assert lan.allows("192.168.10.42") and not lan.allows("192.168.11.42")
    assert not lan.allows("127.0.0.1")


def test_an_entry_that_is_not_a_network_is_refused_by_name() -> None:
    with pytest.raises(VrConfigError, match=r"web.allowed_clients: '192.168.300.0/24' is not"):
        ClientRange.parse(["127.0.0.0/8", "192.168.300.0/24"])


def test_an_empty_range_is_refused_because_no_client_could_connect() -> None:
    with pytest.raises(VrConfigError, match=r"web.allowed_clients is empty"):
        ClientRange.parse([])
