"""Declare ROS parameters from a frozen config dataclass, once, with its typed defaults.

`declare_config(node, "streamer", StreamerConfig)` declares `streamer.<field>` for every field of
a simple type (bool, int, float, str, tuples of numbers or strings) and returns the validated
dataclass; a bad value raises ConfigError (a ValueError) naming `streamer.<field>`.
"""

from __future__ import annotations

import dataclasses
import difflib
import typing
from collections.abc import Iterable
from typing import Any, TypeVar

from rclpy.node import Node
from rclpy.parameter import Parameter

from exucobot_bridge.errors import ConfigError

T = TypeVar("T")
_SIMPLE = (bool, int, float, str)


def _ros_default(value: Any) -> Any | None:
    if isinstance(value, _SIMPLE):
        return value
    if isinstance(value, tuple) and value and all(isinstance(v, int | float) for v in value):
        return [float(v) for v in value]
    if isinstance(value, tuple) and value and all(isinstance(v, str) for v in value):
        return list(value)
    return None  # not a ROS parameter (nested config, profile object, empty tuple ...)


def declare_config(node: Node, prefix: str, cls: type[T], overrides: dict[str, Any] | None = None,
                   skip: tuple[str, ...] = ()) -> T:
    defaults = cls()  # type: ignore[call-arg]
    hints = typing.get_type_hints(cls)
    values: dict[str, Any] = dict(overrides or {})
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        if f.name in skip or f.name in values:
            continue
        default = _ros_default(getattr(defaults, f.name))
        if default is None:
            continue
        name = f"{prefix}.{f.name}" if prefix else f.name
        value = node.declare_parameter(name, default).value
        if isinstance(default, list):
            value = tuple(value)
        elif hints.get(f.name) is float and isinstance(value, int):
            value = float(value)
        values[f.name] = value
    try:
        return dataclasses.replace(defaults, **values)  # type: ignore[type-var]
    except ConfigError as exc:
        raise ConfigError(f"parameters {prefix + '.' if prefix else ''}*: {exc}") from exc


def declare_str_list(node: Node, name: str, default: list[str]) -> list[str]:
    """A string-array parameter (an empty default would otherwise be typed as a byte array)."""
    value = node.declare_parameter(name, Parameter.Type.STRING_ARRAY).value
    return list(default) if value is None else list(value)


STRICT_PARAMETERS = "strict_parameters"
"""Every node's bool parameter: refuse to start (exit 2) on a parameter it does not declare."""


def undeclared_parameters(given: Iterable[str], declared: Iterable[str]) -> list[str]:
    """One message per name in `given` (a params file's or `-p` overrides for this node) that is
    not in `declared`, naming the closest declared name when there is one. Sorted by name."""
    known = sorted(set(declared))
    out = []
    for name in sorted(set(given) - set(known)):
        close = difflib.get_close_matches(name, known, n=1, cutoff=0.75)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        out.append(f"parameter '{name}' is not a parameter of this node{hint}: ignored")
    return out


def check_parameters(node: Node) -> list[str]:
    """Declare `strict_parameters` on `node` and return the messages of `undeclared_parameters`
    for what its parameter overrides (params file, `-p`) name that it did not declare; with
    strict_parameters true, raise ConfigError listing them instead."""
    strict = bool(node.declare_parameter(STRICT_PARAMETERS, False).value)
    given = node._parameter_overrides.keys()  # rclpy keeps this node's overrides there
    problems = undeclared_parameters(given, node._parameters.keys())
    if problems and strict:
        raise ConfigError(f"{STRICT_PARAMETERS}: " + "; ".join(problems))
    return problems
