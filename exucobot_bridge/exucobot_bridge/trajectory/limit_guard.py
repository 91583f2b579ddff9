"""Last line before the robot: every commanded twist is feasible by the robot's own judgement.

The robot differentiates consecutive 1 ms commands by backward Euler, a_k = (v_k - v_{k-1})/dt
and j_k = (a_k - a_{k-1})/dt, and compares the norms of the translational and rotational parts
with its limits. The guard judges exactly that way and picks, per 3-vector group, an
acceleration a_k for v_k = v_{k-1} + a_k·dt that satisfies

    |a_k - a_{k-1}| ≤ J·dt                         (jerk)
    |a_k| ≤ A                                        (acceleration)
    max(|v_k|, |v_k + a_k·|a_k|/(2J)|) + |a_k|·dt ≤ V    (velocity, with room to brake)

The last line is a viability condition: bringing a_k to zero at the jerk limit moves the
velocity along the segment from v_k to v_k + a_k·|a_k|/(2J), whose norm is largest at an end;
from any state that satisfies it, reducing |a| by J·dt per tick keeps it satisfied, so the
guard can never run into a state where all next commands violate a limit. (A braking
acceleration, against v, costs no velocity room: the looser |v_k| + |a_k|²/(2J) held a stop
from top speed back at its start.) The guard clips the wanted acceleration to the jerk ball,
projects it into the acceleration ball (non-expansive, so the jerk bound still holds) and, if
the velocity condition fails, bisects towards the braking acceleration (|a_{k-1}| reduced by
J·dt, which always satisfies it). Limits are scaled by
`limit_scale` (< 1) to keep a margin for rounding and for the robot's own filtering.

Every tick where the command differs from the wish is counted as a clamp.
"""

from __future__ import annotations

import math

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.trajectory.limit_profiles import LimitProfile

_BISECTION_STEPS = 24


class LimitGuard:
    """Stateful limiter of a 6-D twist [vx, vy, vz, wx, wy, wz] (m/s, rad/s).

    After `limit(...)`, `command` (list of 6 floats) holds the twist to send. State is the
    previous command and its backward-Euler acceleration, as the robot sees them.
    """

    def __init__(self, profile: LimitProfile, tick_s: float = 0.001, limit_scale: float = 0.95):
        if not 0.0 < limit_scale <= 1.0:
            raise ConfigError(f"limit_scale must be in (0, 1], got {limit_scale}")
        if not tick_s > 0.0:
            raise ConfigError(f"tick_s must be > 0, got {tick_s}")
        self.profile = profile
        self.tick_s = tick_s
        self.limit_scale = limit_scale
        s = limit_scale
        self._translation = (
            s * profile.translation_velocity_m_s,
            s * profile.translation_acceleration_m_s2,
            s * profile.translation_jerk_m_s3,
        )
        self._nominal_translation = self._translation
        self._rotation = (
            s * profile.rotation_velocity_rad_s,
            s * profile.rotation_acceleration_rad_s2,
            s * profile.rotation_jerk_rad_s3,
        )
        self.command = [0.0] * 6
        self.acceleration = [0.0] * 6
        self.clamps = 0
        self.clamps_jerk = 0
        self.clamps_acceleration = 0
        self.clamps_velocity = 0

    def reset(self) -> None:
        """Forget the previous command (robot at rest); counters are kept."""
        self.command = [0.0] * 6
        self.acceleration = [0.0] * 6

    def widen_translation_acceleration(self, acceleration_m_s2: float) -> None:
        """Let the translation acceleration norm reach `acceleration_m_s2` (never less than
        the profile's): for a stop planned within the joint limits of the present
        configuration (kinematics/stop_budget.py), which may brake harder than the envelope.
        Jerk and velocity limits stay."""
        V, A, J = self._nominal_translation
        self._translation = (V, max(A, acceleration_m_s2), J)

    def narrow_translation_acceleration(self) -> bool:
        """Back towards the profile's acceleration limit after a widened stop: the limit
        becomes the present acceleration norm (it can only shrink, at the jerk limit) until
        that is within the profile's. True once it is back."""
        V, A, J = self._nominal_translation
        a = self.acceleration
        norm = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
        if norm <= A:
            self._translation = self._nominal_translation
            return True
        self._translation = (V, min(norm, self._translation[1]), J)
        return False

    def limit(
        self,
        vx: float,
        vy: float,
        vz: float,
        wx: float = 0.0,
        wy: float = 0.0,
        wz: float = 0.0,
    ) -> bool:
        """Turn the wished twist into the next feasible command; True if it had to clamp."""
        clamped = self._group(0, vx, vy, vz, self._translation)
        c, a = self.command, self.acceleration
        if wx or wy or wz or c[3] or c[4] or c[5] or a[3] or a[4] or a[5]:
            clamped = self._group(3, wx, wy, wz, self._rotation) or clamped
        if clamped:
            self.clamps += 1
        return clamped

    def _group(
        self, k: int, wx: float, wy: float, wz: float, limits: tuple[float, float, float]
    ) -> bool:
        V, A, J = limits
        dt = self.tick_s
        c, acc = self.command, self.acceleration
        px, py, pz = c[k], c[k + 1], c[k + 2]
        qx, qy, qz = acc[k], acc[k + 1], acc[k + 2]
        ax, ay, az = (wx - px) / dt, (wy - py) / dt, (wz - pz) / dt
        clamped = False
        r = J * dt
        dx, dy, dz = ax - qx, ay - qy, az - qz
        n = math.sqrt(dx * dx + dy * dy + dz * dz)
        if n > r:
            f = r / n
            ax, ay, az = qx + dx * f, qy + dy * f, qz + dz * f
            clamped = True
            self.clamps_jerk += 1
        n = math.sqrt(ax * ax + ay * ay + az * az)
        if n > A:
            f = A / n
            ax, ay, az = ax * f, ay * f, az * f
            clamped = True
            self.clamps_acceleration += 1
        if _velocity_margin(px, py, pz, ax, ay, az, dt, J) > V:
            # braking acceleration: |a_prev| reduced by J·dt, always viable
            qn = math.sqrt(qx * qx + qy * qy + qz * qz)
            f = (1.0 - r / qn) if qn > r else 0.0
            bx, by, bz = qx * f, qy * f, qz * f
            lo, hi = 0.0, 1.0
            for _ in range(_BISECTION_STEPS):
                mid = 0.5 * (lo + hi)
                m = _velocity_margin(
                    px,
                    py,
                    pz,
                    bx + mid * (ax - bx),
                    by + mid * (ay - by),
                    bz + mid * (az - bz),
                    dt,
                    J,
                )
                if m <= V:
                    lo = mid
                else:
                    hi = mid
            ax, ay, az = bx + lo * (ax - bx), by + lo * (ay - by), bz + lo * (az - bz)
            clamped = True
            self.clamps_velocity += 1
        nx, ny, nz = px + ax * dt, py + ay * dt, pz + az * dt
        c[k], c[k + 1], c[k + 2] = nx, ny, nz
        # store the acceleration exactly as the robot will compute it from the sent values
        acc[k], acc[k + 1], acc[k + 2] = (nx - px) / dt, (ny - py) / dt, (nz - pz) / dt
        return clamped


def _velocity_margin(
    px: float, py: float, pz: float, ax: float, ay: float, az: float, dt: float, J: float
) -> float:
    """The largest speed reachable from the next command if its acceleration is then brought
    to zero at the jerk limit, plus one tick of it: the velocity moves along the segment from
    v to v + a·|a|/(2J), and a norm is largest at one of a segment's ends."""
    vx, vy, vz = px + ax * dt, py + ay * dt, pz + az * dt
    a2 = ax * ax + ay * ay + az * az
    a = math.sqrt(a2)
    k = a / (2.0 * J)
    ex, ey, ez = vx + ax * k, vy + ay * k, vz + az * k
    return max(math.sqrt(vx * vx + vy * vy + vz * vz),
               math.sqrt(ex * ex + ey * ey + ez * ez)) + a * dt


def backward_euler_peaks(
    twists: np.ndarray, tick_s: float = 0.001, initial_twist: np.ndarray | None = None
) -> dict[str, float]:
    """Peak norms of velocity, acceleration and jerk the robot would compute from commands.

    twists: (N, 6) commands sent every `tick_s`; the robot's state before the first one is
    `initial_twist` (zero, at rest) with zero acceleration. Keys: translation_velocity,
    translation_acceleration, translation_jerk and the rotation_* counterparts.
    """
    start = np.zeros((1, 6)) if initial_twist is None else np.reshape(initial_twist, (1, 6))
    v = np.vstack([start, np.asarray(twists, dtype=float)])
    a = np.diff(v, axis=0) / tick_s
    a = np.vstack([np.zeros((1, 6)), a])
    j = np.diff(a, axis=0) / tick_s
    peaks: dict[str, float] = {}
    for name, cols in (("translation", slice(0, 3)), ("rotation", slice(3, 6))):
        peaks[f"{name}_velocity"] = float(np.max(np.linalg.norm(v[1:, cols], axis=1)))
        peaks[f"{name}_acceleration"] = float(np.max(np.linalg.norm(a[1:, cols], axis=1)))
        peaks[f"{name}_jerk"] = float(np.max(np.linalg.norm(j[:, cols], axis=1)))
    return peaks


def within_limits(peaks: dict[str, float], profile: LimitProfile) -> bool:
    """True if all peaks from `backward_euler_peaks` respect `profile` (unscaled)."""
    p = profile
    return (
        peaks["translation_velocity"] <= p.translation_velocity_m_s
        and peaks["translation_acceleration"] <= p.translation_acceleration_m_s2
        and peaks["translation_jerk"] <= p.translation_jerk_m_s3
        and peaks["rotation_velocity"] <= p.rotation_velocity_rad_s
        and peaks["rotation_acceleration"] <= p.rotation_acceleration_rad_s2
        and peaks["rotation_jerk"] <= p.rotation_jerk_rad_s3
    )
