"""Reading a model's numeric parameters: defaults, unknown names and bad values reported."""

from __future__ import annotations

import math
from collections.abc import Mapping

from exucobot_bridge.errors import ConfigError


def read_float_params(
    params: Mapping[str, object],
    defaults: Mapping[str, float],
    model: str,
) -> dict[str, float]:
    """Merge ``params`` over ``defaults``; every value must be a finite number.

    Raises:
        ConfigError: naming the model and the parameter for an unknown name (listing the valid
            ones) or a non-numeric / non-finite value.
    """
    unknown = sorted(set(params) - set(defaults))
    if unknown:
        raise ConfigError(
            f"model '{model}': unknown parameter(s) {', '.join(unknown)}; "
            f"valid: {', '.join(sorted(defaults))}"
        )
    values = dict(defaults)
    for name, value in params.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"model '{model}': parameter {name} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"model '{model}': parameter {name} must be finite, got {value}")
        values[name] = float(value)
    return values


def require_positive(values: Mapping[str, float], names: tuple[str, ...], model: str) -> None:
    """Raise ConfigError naming the first of ``names`` whose value is not > 0."""
    for name in names:
        if values[name] <= 0.0:
            raise ConfigError(f"model '{model}': parameter {name} must be > 0, got {values[name]}")


def require_non_negative(values: Mapping[str, float], names: tuple[str, ...], model: str) -> None:
    """Raise ConfigError naming the first of ``names`` whose value is < 0."""
    for name in names:
        if values[name] < 0.0:
            raise ConfigError(f"model '{model}': parameter {name} must be >= 0, got {values[name]}")
