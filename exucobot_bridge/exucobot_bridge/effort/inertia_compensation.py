"""Inertia compensation of the reported wrench with the measured end-effector acceleration.

The robot's external-wrench estimate (Franka O_F_ext_hat_K) contains Λ·a: the inertial reaction
of every mass at the end-effector the robot's model does not hold (a knob, a tool, and on a real
arm the errors of its own dynamic model, which act like a large, direction-dependent mass), at
the EE acceleration a. In the haptic loop a is the model's own UIP acceleration, delayed; fed back
as a "user force" it makes the loop a neutral delay system that oscillates once Λ is large enough
compared with the simulated mass (see ``docs/stability.md``). This stage removes it at 1 kHz,
where wrench and acceleration belong to the same tick:

    wrench_compensated = wrench_reported − [Λ̂ â; 0],

â being the second backward difference of the measured EE position over the robot's own clock
(optionally low-passed) and Λ̂ a configured or identified (:func:`identify_apparent_mass`)
3x3 apparent mass in the base frame. Sign: the robot reports +Λ·a (its compensating effort), so
subtracting Λ̂·â leaves −(user wrench) + offsets + noise, as if the EE had no mass.

Per tick it does a few float operations and writes into a preallocated array (no allocation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exucobot_bridge.errors import ConfigError

_ISOTROPIC_KNOB = (0.1, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.1)


@dataclass(frozen=True)
class InertiaCompensationConfig:
    """Parameters of :class:`InertiaCompensation` (validated; ConfigError names the field).

    mass_matrix_kg: the apparent mass Λ̂ to remove, 3x3 row-major (9 values), base frame, kg;
        symmetric positive semi-definite. Default 0.1 kg isotropic: the thesis knob (hollow PLA
        sphere plus flange), which is also the mock Panda's default `mass_kg`. All zeros = off.
    acceleration_cutoff_hz: cutoff of a first-order low-pass on â, Hz; None = unfiltered (right
        for the noise-free mock; on hardware choose it from the position noise: a low-pass
        leaves Λ̂·(a − LP(a)), about Λ̂·(ω/ω_c)·a, uncompensated).
    """

    mass_matrix_kg: tuple[float, ...] = _ISOTROPIC_KNOB
    acceleration_cutoff_hz: float | None = None

    def __post_init__(self) -> None:
        values = tuple(self.mass_matrix_kg)
        if len(values) != 9 or not all(
                isinstance(v, int | float) and math.isfinite(v) for v in values):
            raise ConfigError(f"mass_matrix_kg={self.mass_matrix_kg!r} must be 9 finite numbers "
                              "(a 3x3 matrix, row-major, kg)")
        matrix = np.array(values, dtype=float).reshape(3, 3)
        if not np.allclose(matrix, matrix.T, atol=1e-9):
            raise ConfigError(f"mass_matrix_kg={values!r} must be symmetric")
        if np.linalg.eigvalsh(matrix).min() < -1e-9:
            raise ConfigError(f"mass_matrix_kg={values!r} must be positive semi-definite "
                              "(a mass is never negative)")
        if np.abs(matrix).max() > 100.0:
            raise ConfigError(f"mass_matrix_kg={values!r}: entries above 100 kg are not an "
                              "end-effector mass")
        cutoff = self.acceleration_cutoff_hz
        if cutoff is not None and not (math.isfinite(cutoff) and cutoff > 0.0):
            raise ConfigError(f"acceleration_cutoff_hz={cutoff!r} must be > 0 Hz or None")
        object.__setattr__(self, "mass_matrix_kg", tuple(float(v) for v in values))

    @classmethod
    def isotropic(cls, mass_kg: float, acceleration_cutoff_hz: float | None = None
                  ) -> InertiaCompensationConfig:
        """Λ̂ = mass_kg · I."""
        m = float(mass_kg)
        return cls((m, 0.0, 0.0, 0.0, m, 0.0, 0.0, 0.0, m), acceleration_cutoff_hz)

    @property
    def enabled(self) -> bool:
        return any(v != 0.0 for v in self.mass_matrix_kg)


class InertiaCompensation:
    """Removes Λ̂·â from the reported wrench each control tick; see the module docstring.

    The first two ticks after :meth:`reset` have no acceleration estimate (â = 0). A tick whose
    time did not advance keeps the previous estimate.
    """

    def __init__(self, config: InertiaCompensationConfig) -> None:
        self.config = config
        self._m = config.mass_matrix_kg
        self._enabled = config.enabled
        self._cutoff_hz = config.acceleration_cutoff_hz
        self._out = np.zeros(6)
        self.reset()

    def reset(self) -> None:
        """Forget the position history (after a recovery or a jump of the measured pose)."""
        self._time_ns: int | None = None
        self._p = (0.0, 0.0, 0.0)
        self._v: tuple[float, float, float] | None = None
        self._a = [0.0, 0.0, 0.0]

    @property
    def acceleration_base_m_s2(self) -> tuple[float, float, float]:
        """The current acceleration estimate â, base frame, m/s²."""
        return (self._a[0], self._a[1], self._a[2])

    def update(self, time_ns: int, position_base_m: ArrayLike, wrench_base: ArrayLike
               ) -> NDArray[np.float64]:
        """Feed one tick's measured EE position (3,) m and reported wrench (6,) [N, N·m], both
        base frame, at robot time `time_ns`; returns the compensated wrench (6,) — the same
        array every call (overwritten)."""
        p0, p1, p2 = (float(x) for x in position_base_m)  # type: ignore[union-attr, arg-type]
        if self._time_ns is not None and time_ns > self._time_ns:
            dt = (time_ns - self._time_ns) * 1e-9
            px, py, pz = self._p
            v = ((p0 - px) / dt, (p1 - py) / dt, (p2 - pz) / dt)
            if self._v is not None:
                a = self._a
                if self._cutoff_hz is None:
                    alpha = 1.0
                else:
                    alpha = 1.0 - math.exp(-2.0 * math.pi * self._cutoff_hz * dt)
                for i in range(3):
                    a[i] += alpha * ((v[i] - self._v[i]) / dt - a[i])
            self._v = v
        if self._time_ns is None or time_ns > self._time_ns:
            self._time_ns = time_ns
            self._p = (p0, p1, p2)
        out = self._out
        out[:] = wrench_base
        if self._enabled:
            m, (a0, a1, a2) = self._m, self._a
            out[0] -= m[0] * a0 + m[1] * a1 + m[2] * a2
            out[1] -= m[3] * a0 + m[4] * a1 + m[5] * a2
            out[2] -= m[6] * a0 + m[7] * a1 + m[8] * a2
        return out


def identify_apparent_mass(acceleration_base_m_s2: ArrayLike, force_base_n: ArrayLike
                           ) -> tuple[float, ...]:
    """Least-squares apparent mass from an untouched excitation motion.

    acceleration_base_m_s2 (n, 3) and force_base_n (n, 3): measured EE acceleration and reported
    force (offsets removed or not: a constant offset is fitted and dropped) at the same ticks.
    Returns Λ̂ as 9 values row-major, symmetrised, ready for
    :class:`InertiaCompensationConfig`. Raises ValueError when the motion does not excite all
    three directions (the fit would be undetermined).
    """
    a = np.asarray(acceleration_base_m_s2, dtype=float)
    f = np.asarray(force_base_n, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape != f.shape:
        raise ValueError(f"acceleration {a.shape} and force {f.shape} must both be (n, 3)")
    a0 = a - a.mean(axis=0)
    f0 = f - f.mean(axis=0)
    singular = np.linalg.svd(a0, compute_uv=False)
    if singular.min() < 1e-6 * max(singular.max(), 1e-12) or singular.max() == 0.0:
        raise ValueError("the excitation does not accelerate the EE along all three axes; "
                         f"singular values {singular.tolist()}")
    solution, *_ = np.linalg.lstsq(a0, f0, rcond=None)  # f0 ≈ a0 @ Λᵀ
    mass = solution.T
    mass = 0.5 * (mass + mass.T)
    return tuple(float(v) for v in mass.reshape(9))
