"""Read-only arrays for the typed immutable values (RobotState, MbsState arrays, transforms):
a frozen dataclass holding a writeable array would not be immutable."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def read_only_copy(values: ArrayLike, shape: tuple[int, ...] | None = None
                   ) -> NDArray[np.float64]:
    """A float copy of `values` (reshaped to `shape` when given) that cannot be written."""
    array = np.array(values, dtype=float)
    if shape is not None:
        array = array.reshape(shape)
    array.flags.writeable = False
    return array


def read_only_in_place(array: NDArray[np.float64]) -> NDArray[np.float64]:
    """`array` itself, made unwritable: for arrays created this call and owned by no one else
    (no copy, on the 1 kHz path)."""
    array.flags.writeable = False
    return array
