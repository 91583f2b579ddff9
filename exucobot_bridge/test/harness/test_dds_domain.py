"""Parallel test workers take DDS domains from disjoint shares."""

from __future__ import annotations

import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.harness import dds_domain


def domains_of(monkeypatch: pytest.MonkeyPatch, slot: str, calls: int) -> set[int]:
    monkeypatch.setenv(dds_domain.SLOT_VARIABLE, slot)
    return {dds_domain.fresh_domain() for _ in range(calls)}


def test_two_workers_never_share_a_domain_and_each_call_is_new(monkeypatch) -> None:
    share = dds_domain.HIGHEST_DOMAIN // 2
    first = domains_of(monkeypatch, "0/2", share)
    second = domains_of(monkeypatch, "1/2", share)
    assert len(first) == len(second) == share  # no repeat within a worker's share
    assert not first & second
    assert min(first | second) >= 1 and max(first | second) <= dds_domain.HIGHEST_DOMAIN


def test_without_a_slot_every_domain_is_available(monkeypatch) -> None:
    monkeypatch.delenv(dds_domain.SLOT_VARIABLE, raising=False)
    assert dds_domain.domain_slot() == (0, 1)


@pytest.mark.parametrize("slot", ["2/2", "x/2", "1", "-1/3"])
def test_a_malformed_slot_is_named(monkeypatch, slot: str) -> None:
    monkeypatch.setenv(dds_domain.SLOT_VARIABLE, slot)
    with pytest.raises(ConfigError, match=f"EXUCOBOT_DOMAIN_SLOT={slot!r}"):
        dds_domain.fresh_domain()
