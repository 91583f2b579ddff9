"""Deadband and clamp shaping functions of the effort pipeline (pure, vectorised)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def soft_deadband(value: ArrayLike, threshold: ArrayLike) -> NDArray[np.float64]:
    """Per-component soft deadband: ``sign(x) * max(|x| - threshold, 0)``.

    Zero inside the band, and outside it the threshold is subtracted, so the output is continuous
    (no jump at the threshold, unlike the original, which passed the full value once past it) and
    1-Lipschitz: ``|f(a) - f(b)| <= |a - b|`` per component.

    Args:
        value: any shape, any unit.
        threshold: same unit, broadcastable to ``value``, >= 0.
    """
    x = np.asarray(value, dtype=float)
    result: NDArray[np.float64] = np.sign(x) * np.maximum(
        np.abs(x) - np.asarray(threshold, dtype=float), 0.0
    )
    return result


def clamp_norm(vector: ArrayLike, max_norm: float) -> NDArray[np.float64]:
    """Scale ``vector`` down to Euclidean norm ``max_norm`` if longer; direction is preserved."""
    v = np.asarray(vector, dtype=float)
    norm = float(np.linalg.norm(v))
    if norm <= max_norm:
        return v.copy()
    return v * (max_norm / norm)
