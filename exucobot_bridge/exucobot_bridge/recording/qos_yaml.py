"""A publisher's offered QoS as the `offered_qos_profiles` YAML rosbag2 (Jazzy) keeps."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import yaml

INFINITE_S = 9223372036
INFINITE_NS = 854775807


@dataclass(frozen=True)
class OfferedQos:
    """One publisher's QoS, policy names as rosbag2 writes them; durations ns (None: infinite)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int | None = None
    lifespan_ns: int | None = None
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int | None = None
    avoid_ros_namespace_conventions: bool = False


def _duration(ns: int | None) -> dict[str, int]:
    if ns is None:
        return {"sec": INFINITE_S, "nsec": INFINITE_NS}
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def offered_qos_yaml(profiles: Sequence[OfferedQos]) -> str:
    """The YAML list rosbag2 stores in channel metadata under `offered_qos_profiles`."""
    text: str = yaml.safe_dump([{
        "history": q.history,
        "depth": q.depth,
        "reliability": q.reliability,
        "durability": q.durability,
        "deadline": _duration(q.deadline_ns),
        "lifespan": _duration(q.lifespan_ns),
        "liveliness": q.liveliness,
        "liveliness_lease_duration": _duration(q.liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": q.avoid_ros_namespace_conventions,
    } for q in profiles], sort_keys=False)
    return text
