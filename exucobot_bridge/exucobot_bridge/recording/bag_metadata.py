"""The `rosbag2` metadata record rosbag2's MCAP storage plugin writes into every file it closes.

rosbag2 (Jazzy) reads the bag's metadata version from this record's `serialized_metadata` YAML;
without the record it assumes version 8 and parses each channel's `offered_qos_profiles` with
integer policies (`reliability: 1`), so the policy names version 9 writes (`reliable`) — the
ones `qos_yaml` writes — would not parse and `ros2 bag info/play` would fail on the file.
The YAML carries the keys rosbag2's `BagMetadata` decoder requires for its version.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import yaml

RECORD_NAME = "rosbag2"
BAG_METADATA_VERSION = 9  # Jazzy
STORAGE_IDENTIFIER = "mcap"
DEFAULT_ROS_DISTRO = "jazzy"


@dataclass(frozen=True)
class TopicCount:
    """One channel of the file: rosbag2's TopicMetadata plus its message count."""

    name: str
    type_name: str
    offered_qos_profiles: str
    type_hash: str
    message_count: int


def rosbag2_metadata(file_name: str, start_ns: int, end_ns: int,
                     topics: Sequence[TopicCount],
                     custom_data: Mapping[str, str] | None = None) -> dict[str, str]:
    """The record's key/values for one file: `serialized_metadata` and `ROS_DISTRO`.

    start_ns/end_ns: the first and last message log times (0, 0 for a file without messages).
    """
    if end_ns < start_ns:
        raise ValueError(f"end_ns {end_ns} before start_ns {start_ns}")
    distro = os.environ.get("ROS_DISTRO") or DEFAULT_ROS_DISTRO
    count = sum(t.message_count for t in topics)
    duration = {"nanoseconds": end_ns - start_ns}
    starting = {"nanoseconds_since_epoch": start_ns}
    bag = {
        "version": BAG_METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": duration,
        "starting_time": starting,
        "message_count": count,
        "topics_with_message_count": [{
            "topic_metadata": {
                "name": t.name,
                "type": t.type_name,
                "serialization_format": "cdr",
                "offered_qos_profiles": t.offered_qos_profiles,
                "type_description_hash": t.type_hash,
            },
            "message_count": t.message_count,
        } for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name, "starting_time": starting, "duration": duration,
                   "message_count": count}],
        "custom_data": dict(custom_data or {}),
        "ros_distro": distro,
    }
    return {"serialized_metadata": yaml.safe_dump(bag, sort_keys=False),
            "ROS_DISTRO": distro}
