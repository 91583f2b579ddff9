"""Pose-dependent static offsets of the Panda's external-wrench estimate (thesis Tables 3.1/3.2).

The thesis measured, with nothing touching the robot, the mean of `O_F_ext_hat_K` at three joint
configurations (3 s each). This model reproduces those three means exactly at those poses and
relaxes smoothly to their average far from them: a Gaussian radial-basis interpolation in joint
space, offset(q) = mean + Σ_i α_i exp(-|q - q_i|² / ℓ²), with α solved from the table.
The real offsets come from model errors (payload, friction); only their size and their variation
with the pose are reproduced, not their physics.
"""

from __future__ import annotations

from typing import cast

import numpy as np

# Table 3.2: joint configurations in rad.
THESIS_POSES_Q_RAD = np.array(
    [
        [-0.079, 0.696, 0.132, -1.692, -0.161, 2.345, 0.084],
        [0.120, 0.505, -0.099, -1.916, 0.038, 2.462, -0.041],
        [-0.234, -1.417, -0.363, -1.753, -0.948, 1.233, -1.031],
    ]
)
# Table 3.1: mean measured [f_x, f_y, f_z] in N and [τ_x, τ_y, τ_z] in N·m at those poses.
THESIS_OFFSETS_WRENCH = np.array(
    [
        [0.888, -0.788, 0.960, -0.159, 0.181, 0.179],
        [1.415, -0.022, 0.775, 0.136, -0.227, -0.036],
        [0.482, 1.616, -1.646, 0.628, -0.166, -0.011],
    ]
)
DEFAULT_LENGTH_RAD = 0.7


class StaticOffsetModel:
    """offset(q) (6,) in N / N·m, exact at the thesis poses, `scale` times the table's size."""

    def __init__(self, length_rad: float = DEFAULT_LENGTH_RAD, scale: float = 1.0) -> None:
        self._inv_length_sq = 1.0 / (length_rad * length_rad)
        self._mean = THESIS_OFFSETS_WRENCH.mean(axis=0) * scale
        basis = self._basis_matrix()
        self._alpha = np.linalg.solve(basis, THESIS_OFFSETS_WRENCH * scale - self._mean)

    def _basis_matrix(self) -> np.ndarray:
        diff = THESIS_POSES_Q_RAD[:, None, :] - THESIS_POSES_Q_RAD[None, :, :]
        return cast("np.ndarray", np.exp(-np.sum(diff * diff, axis=2) * self._inv_length_sq))

    def offset(self, q_rad: np.ndarray) -> np.ndarray:
        """Static wrench offset (6,) at configuration `q_rad` (7,)."""
        diff = THESIS_POSES_Q_RAD - q_rad
        weights = np.exp(-np.einsum("ij,ij->i", diff, diff) * self._inv_length_sq)
        return cast("np.ndarray", self._mean + weights @ self._alpha)
