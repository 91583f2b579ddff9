"""The yardstick of a follower: the offline optimum (a linear program, scipy's HiGHS).

A follower that knows the whole reference in advance and respects per-axis velocity and
acceleration limits: on a grid of `step_s`, position x, velocity v and acceleration u per axis
with x' = x + h v + h²/2 u, v' = v + h u, |v| <= V, |u| <= A, starting at the reference's
first position at rest, minimise the largest |x - r| over the grid. No online follower can do
better with the same limits; the tests hold the streamer's follower to a multiple of it.
scipy is a test and benchmark dependency (imported here only).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray


def offline_optimum_m(reference_m: NDArray[np.float64], sample_s: float,
                      velocity_m_s: float, acceleration_m_s2: float,
                      step_s: float = 0.005) -> float:
    """The smallest largest distance, m, a follower within `velocity_m_s` and
    `acceleration_m_s2` keeps from the 1-D `reference_m` (sampled every `sample_s`), starting
    on its first sample at rest."""
    from scipy.optimize import linprog  # a test dependency: only the yardstick needs it
    from scipy.sparse import lil_matrix

    every = max(1, round(step_s / sample_s))
    r = np.asarray(reference_m, dtype=float)[::every]
    h = sample_s * every
    n = len(r)
    if n < 2:
        return 0.0
    # variables: x (n), v (n), u (n - 1), e
    nx, nv, nu = n, n, n - 1
    ix, iv, iu, ie = 0, nx, nx + nv, nx + nv + nu
    total = ie + 1
    eq = lil_matrix((2 * (n - 1) + 2, total))
    beq = np.zeros(2 * (n - 1) + 2)
    for k in range(n - 1):
        row = 2 * k
        eq[row, ix + k + 1], eq[row, ix + k], eq[row, iv + k], eq[row, iu + k] = \
            1.0, -1.0, -h, -0.5 * h * h
        eq[row + 1, iv + k + 1], eq[row + 1, iv + k], eq[row + 1, iu + k] = 1.0, -1.0, -h
    eq[2 * (n - 1), ix] = 1.0
    beq[2 * (n - 1)] = r[0]
    eq[2 * (n - 1) + 1, iv] = 1.0
    ub = lil_matrix((2 * n, total))
    bub = np.zeros(2 * n)
    for k in range(n):  # x - r <= e, r - x <= e
        ub[2 * k, ix + k], ub[2 * k, ie] = 1.0, -1.0
        bub[2 * k] = r[k]
        ub[2 * k + 1, ix + k], ub[2 * k + 1, ie] = -1.0, -1.0
        bub[2 * k + 1] = -r[k]
    bounds = ([(None, None)] * nx + [(-velocity_m_s, velocity_m_s)] * nv
              + [(-acceleration_m_s2, acceleration_m_s2)] * nu + [(0.0, None)])
    cost = np.zeros(total)
    cost[ie] = 1.0
    result = linprog(cost, A_ub=ub.tocsr(), b_ub=bub, A_eq=eq.tocsr(), b_eq=beq, bounds=bounds,
                     method="highs")
    if result.status != 0:
        raise RuntimeError(f"offline optimum: the linear program failed ({result.message})")
    return float(result.x[ie])


def offline_optimum_per_axis_m(reference_base_m: NDArray[np.float64], sample_s: float,
                               velocity_m_s: Sequence[float],
                               acceleration_m_s2: Sequence[float],
                               step_s: float = 0.005) -> tuple[float, float, float]:
    """`offline_optimum_m` of each base axis of an (n, 3) reference, with its own limits."""
    ref = np.asarray(reference_base_m, dtype=float)
    x, y, z = (offline_optimum_m(ref[:, i], sample_s, velocity_m_s[i], acceleration_m_s2[i],
                                 step_s) for i in range(3))
    return x, y, z
