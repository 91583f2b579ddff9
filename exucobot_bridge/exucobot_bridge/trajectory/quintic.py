"""Per-axis polynomial segments between two kinematic states (thesis eq. 3.12-3.17).

A quintic matches position, velocity and acceleration at both ends, so consecutive segments
join with continuous acceleration; the cubic variant matches only position and velocity (its
acceleration jumps at the joints) and exists for comparison. Both are solved in closed form
for t in [0, T], per axis, with plain floats: evaluating is a few dozen float operations.

States are 9-element sequences [px, py, pz, vx, vy, vz, ax, ay, az] (m, m/s, m/s²).
`evaluate_into` writes 12 floats [p(3), v(3), a(3), j(3)] into a caller-owned list.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol


class Segment(Protocol):
    """Anything the player can evaluate: a duration and an evaluation into a 12-float list."""

    duration_s: float

    def evaluate_into(self, t_s: float, out: list[float]) -> None: ...


class PolynomialSegment:
    """Polynomial s(t) = Σ b_i t^i per axis; coefficients b0..b5 for each of x, y, z."""

    __slots__ = ("coefficients", "duration_s")

    def __init__(self, coefficients: list[float], duration_s: float) -> None:
        self.coefficients = coefficients  # 18 floats: axis-major, b0..b5
        self.duration_s = duration_s

    def evaluate_into(self, t_s: float, out: list[float]) -> None:
        """Write p, v, a, j at segment time `t_s` (s; extrapolates outside [0, T])."""
        c = self.coefficients
        t = t_s
        t2 = t * t
        t3 = t2 * t
        t4 = t3 * t
        for axis in range(3):
            k = 6 * axis
            b0, b1, b2, b3, b4, b5 = c[k], c[k + 1], c[k + 2], c[k + 3], c[k + 4], c[k + 5]
            out[axis] = b0 + b1 * t + b2 * t2 + b3 * t3 + b4 * t4 + b5 * t4 * t
            out[3 + axis] = b1 + 2.0 * b2 * t + 3.0 * b3 * t2 + 4.0 * b4 * t3 + 5.0 * b5 * t4
            out[6 + axis] = 2.0 * b2 + 6.0 * b3 * t + 12.0 * b4 * t2 + 20.0 * b5 * t3
            out[9 + axis] = 6.0 * b3 + 24.0 * b4 * t + 60.0 * b5 * t2


def quintic_segment(
    start: Sequence[float], end: Sequence[float], duration_s: float
) -> PolynomialSegment:
    """Quintic per axis from state `start` to state `end` in `duration_s` (> 0) seconds."""
    T = duration_s
    T2 = T * T
    T3 = T2 * T
    c: list[float] = [0.0] * 18
    for axis in range(3):
        p0, v0, a0 = start[axis], start[3 + axis], start[6 + axis]
        p1, v1, a1 = end[axis], end[3 + axis], end[6 + axis]
        dp = p1 - p0
        k = 6 * axis
        c[k] = p0
        c[k + 1] = v0
        c[k + 2] = 0.5 * a0
        c[k + 3] = (20.0 * dp - (8.0 * v1 + 12.0 * v0) * T - (3.0 * a0 - a1) * T2) / (2.0 * T3)
        c[k + 4] = (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * T + (3.0 * a0 - 2.0 * a1) * T2) / (
            2.0 * T3 * T
        )
        c[k + 5] = (12.0 * dp - 6.0 * (v1 + v0) * T - (a0 - a1) * T2) / (2.0 * T3 * T2)
    return PolynomialSegment(c, T)


def cubic_segment(
    start: Sequence[float], end: Sequence[float], duration_s: float
) -> PolynomialSegment:
    """Cubic per axis matching position and velocity only (accelerations are ignored)."""
    T = duration_s
    T2 = T * T
    c: list[float] = [0.0] * 18
    for axis in range(3):
        p0, v0 = start[axis], start[3 + axis]
        p1, v1 = end[axis], end[3 + axis]
        dp = p1 - p0
        k = 6 * axis
        c[k] = p0
        c[k + 1] = v0
        c[k + 2] = (3.0 * dp - (2.0 * v0 + v1) * T) / T2
        c[k + 3] = (-2.0 * dp + (v0 + v1) * T) / (T2 * T)
    return PolynomialSegment(c, T)
