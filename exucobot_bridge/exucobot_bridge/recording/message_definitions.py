"""Dependency-expanded `ros2msg` message definitions, as rosbag2 writes them into MCAP schemas.

The root type's .msg text comes first; every type it uses (transitively, each once, in order of
first use) follows after a line of 80 '=' and a `MSG: pkg/Type` line — the dependency named as
a .msg field spells a type, as rosbag2's LocalMessageDefinitionSource writes it (Foxglove's
decoders look the dependencies up by that name and found none under `pkg/msg/Type`). The .msg
files are read from the `share/<pkg>/msg/` directories of the ament prefixes
(AMENT_PREFIX_PATH, then the running interpreter's prefix), where both a Jazzy install and the
embedded venv keep them.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

from exucobot_bridge.recording.errors import MessageDefinitionError

SEPARATOR = "=" * 80
PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
})
_TYPE_NAME = re.compile(r"^(?P<pkg>[A-Za-z][\w]*)/(?:msg/)?(?P<name>[A-Z]\w*)$")


def normalise_type(type_name: str) -> tuple[str, str]:
    """'geometry_msgs/msg/Pose' or 'geometry_msgs/Pose' -> ('geometry_msgs', 'Pose')."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise MessageDefinitionError(f"{type_name!r} is not a message type name "
                                     "(expected 'package/msg/Type')")
    return match["pkg"], match["name"]


def ament_prefixes() -> tuple[Path, ...]:
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(Path(sys.prefix))
    return tuple(dict.fromkeys(prefixes))


def _field_types(package: str, text: str) -> list[tuple[str, str]]:
    """The non-primitive field types of a .msg text, as (package, Type), in order of use."""
    used: list[tuple[str, str]] = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        type_token = line.split()[0]
        base = re.sub(r"\[.*\]$", "", type_token)  # arrays: T[], T[3], T[<=3]
        base = re.sub(r"<=\d+$", "", base)  # bounded strings: string<=10
        if base in PRIMITIVES:
            continue
        if "/" in base:
            used.append(normalise_type(base))
        elif base == "Header":
            used.append(("std_msgs", "Header"))
        else:
            used.append((package, base))
    return used


def _msg_text(package: str, name: str, prefixes: Sequence[Path]) -> str:
    for prefix in prefixes:
        path = prefix / "share" / package / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text()
    searched = ", ".join(str(p / "share" / package / "msg") for p in prefixes)
    raise MessageDefinitionError(f"no definition of {package}/msg/{name}: {name}.msg is not in "
                                 f"{searched}")


@lru_cache(maxsize=256)
def _expanded(type_name: str, prefixes: tuple[Path, ...]) -> str:
    package, name = normalise_type(type_name)
    root = _msg_text(package, name, prefixes)
    parts = [root.rstrip("\n")]
    seen = {(package, name)}
    pending = _field_types(package, root)
    while pending:
        dep = pending.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        text = _msg_text(dep[0], dep[1], prefixes)
        parts.append(f"{SEPARATOR}\nMSG: {dep[0]}/{dep[1]}\n{text.rstrip(chr(10))}")
        pending.extend(_field_types(dep[0], text))
    return "\n".join(parts) + "\n"


def expanded_definition(type_name: str, prefixes: Sequence[Path] | None = None) -> str:
    """The full ros2msg text of `type_name` ('pkg/msg/Type') with all its dependencies."""
    return _expanded(type_name, tuple(prefixes) if prefixes is not None else ament_prefixes())


def schema_name(type_name: str) -> str:
    """The canonical 'pkg/msg/Type' form rosbag2 uses as schema name."""
    package, name = normalise_type(type_name)
    return f"{package}/msg/{name}"
