"""A model's identity as text: module and parameters, so two processes can tell they match."""

from __future__ import annotations

from collections.abc import Mapping


def model_signature(model: str, params: Mapping[str, float]) -> str:
    """'pendulum' + sorted given parameters: 'pendulum length_m=0.5 mass_kg=6.0'. Parameters
    left at their defaults are not listed (both sides then use the module's defaults)."""
    return " ".join([model, *(f"{k}={float(v)!r}" for k, v in sorted(params.items()))])
