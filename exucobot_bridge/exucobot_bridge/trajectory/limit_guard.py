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

With a joint map (kinematics/joint_rate_map.py, rebuilt from the commanded joints every few
ticks) the translation is judged in joint space too: joint i's velocity R_i·v_k + n_i and
acceleration R_i·a_k + c_i + ṅ_i (n_i: the robot's own null-space motion the map measured) are
linear in the command, so the feasible accelerations form a
convex polytope intersected with the balls above. The guard keeps the candidate when it is
inside; otherwise it moves it along the segment from the braking acceleration to the
candidate as far as the linear constraints allow (exactly, per joint) and bisects only if the
braking end of the velocity (R_i·(v_k + a_k·|a_k|/(2J))) still leaves a joint's room. The
braking acceleration stays feasible in joint space (it scales the previous acceleration down,
and the velocity it brakes through lies on the previous tick's braking segment), so the
viability argument carries over to each joint; the Cartesian jerk is then the map's
worst-direction bound, which no joint can turn into more than its own jerk room. (The
robot's own motion is not the guard's to brake: where it, or the configuration term, leaves
no command inside every room, the guard sends the least bad one: a velocity room gives way
first, an acceleration room (which the robot would refuse beyond its limit) only where every
candidate breaks one: `_joint_stage`.) Cartesian
limits become the robot's own (times `limit_scale`) or a narrower cap.

Every tick where the command differs from the wish is counted as a clamp.
"""

from __future__ import annotations

import math

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.kinematics.joint_rate_map import JointRateMap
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
        self._nominal_translation = self._translation  # widened stops narrow back to it
        self._profile_translation = self._translation
        self._joints: tuple[tuple[JointRow, ...], int] | None = None  # rows, ticks old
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
        self.clamps_joint = 0
        self._widened = False

    def reset(self) -> None:
        """Forget the previous command (robot at rest); counters are kept."""
        self.command = [0.0] * 6
        self.acceleration = [0.0] * 6

    def set_joint_map(self, joint_map: JointRateMap | None,
                      caps: tuple[float, float, float] | None = None) -> None:
        """Judge translation against the joint limits of `joint_map` from the next tick on,
        within Cartesian `caps` (m/s, m/s², m/s³; default the profile's), times `limit_scale`;
        the jerk norm is at most the map's worst-direction bound. None: the profile alone."""
        if joint_map is None:
            self._joints = None
            self._nominal_translation = self._profile_translation
        else:
            s = self.limit_scale
            p = self.profile
            cap_v, cap_a, cap_j = caps if caps is not None else (
                p.translation_velocity_m_s, p.translation_acceleration_m_s2,
                p.translation_jerk_m_s3)
            self._nominal_translation = (s * cap_v, s * cap_a,
                                         min(s * cap_j, joint_map.jerk_m_s3))
            J = self._nominal_translation[2]
            self._joints = (tuple((*r, *d, n, nd, vu, vd, ar,
                                   1.0 / (max(math.hypot(*r), 1e-9) * J))
                                  for r, d, n, nd, vu, vd, ar in zip(
                joint_map.rows, joint_map.row_rates, joint_map.offset_velocity_rad_s,
                joint_map.offset_rate_rad_s2, joint_map.velocity_room_up_rad_s,
                joint_map.velocity_room_down_rad_s,
                joint_map.acceleration_room_rad_s2, strict=True)), 0)
        widened_a = self._translation[1]
        V, A, J = self._nominal_translation
        self._translation = (V, max(A, widened_a) if widened_a > A and self._widened else A, J)

    def _joint_rows(self) -> tuple[tuple[JointRow, ...], float]:
        """The map's rows and their age, s: the stage extrapolates them along their rates to
        this tick (R + dR/dt · age), since near a singularity R changes by percents between
        two maps."""
        assert self._joints is not None
        rows, ticks = self._joints
        self._joints = (rows, ticks + 1)
        return rows, ticks * self.tick_s

    def widen_translation_acceleration(self, acceleration_m_s2: float) -> None:
        """Let the translation acceleration norm reach `acceleration_m_s2` (never less than
        the profile's): for a stop planned within the joint limits of the present
        configuration (kinematics/stop_budget.py), which may brake harder than the envelope.
        Jerk and velocity limits stay."""
        V, A, J = self._nominal_translation
        self._translation = (V, max(A, acceleration_m_s2), J)
        self._widened = True

    def narrow_translation_acceleration(self) -> bool:
        """Back towards the profile's acceleration limit after a widened stop: the limit
        becomes the present acceleration norm (it can only shrink, at the jerk limit) until
        that is within the profile's. True once it is back."""
        V, A, J = self._nominal_translation
        a = self.acceleration
        norm = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
        if norm <= A:
            self._translation = self._nominal_translation
            self._widened = False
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
        if k == 0 and self._joints is not None:
            rows, age_s = self._joint_rows()
            joint = _joint_stage(rows, age_s, px, py, pz, qx, qy, qz, ax, ay, az, dt, limits)
            if joint is not None:
                ax, ay, az = joint
                clamped = True
                self.clamps_joint += 1
        nx, ny, nz = px + ax * dt, py + ay * dt, pz + az * dt
        c[k], c[k + 1], c[k + 2] = nx, ny, nz
        # store the acceleration exactly as the robot will compute it from the sent values
        acc[k], acc[k + 1], acc[k + 2] = (nx - px) / dt, (ny - py) / dt, (nz - pz) / dt
        return clamped


JointRow = tuple[float, float, float, float, float, float, float, float, float, float, float,
                 float]
"""One joint in the guard's joint stage: R_i (3), dR_i/dt (3), the robot's offset n_i to R_i v
and its rate (the map's offset_*), velocity room towards the upper and towards the lower end
of its range (≥ 0), acceleration room, 1/(|R_i|·J) (the braking term's factor, see
`_joint_excess`)."""


def _joint_stage(joints: tuple[JointRow, ...], age: float, px: float, py: float, pz: float,
                 qx: float, qy: float, qz: float, ax: float, ay: float, az: float, dt: float,
                 limits: tuple[float, float, float]) -> tuple[float, float, float] | None:
    """None when acceleration (ax, ay, az) after command (px, py, pz) keeps every joint
    viable; else the feasible acceleration closest to it on the segment from a braking one.

    The braking acceleration is the best of four within the jerk ball around the previous
    acceleration q = (qx, qy, qz): q itself, q reduced by J·dt (what keeps the Cartesian
    norms viable), q moved by J·dt in the direction that turns the offending joints back (the
    configuration term keeps pushing a joint at a = 0, which only an opposite acceleration
    holds) and the bisector of the two; best = the smallest excess over an acceleration limit
    (joint or Cartesian: the robot refuses it), then the smallest excess over any room. When
    no candidate keeps every room, a joint's velocity room towards a position limit (its
    stopping speed at half its acceleration room, POSITION_BUFFER_RAD short of the limit) is
    what gives way first: a joint braking at its full room still stops within the buffer."""
    V, A, J = limits
    if _joints_within(joints, age, px, py, pz, ax, ay, az, dt):
        return None
    r = J * dt
    best, best_hard, (ux, uy, uz) = _joint_excess(joints, age, px, py, pz, qx, qy, qz, dt, V,
                                                  A, J)
    bx, by, bz = qx, qy, qz
    qn = math.sqrt(qx * qx + qy * qy + qz * qz)
    sx, sy, sz = (-qx / qn, -qy / qn, -qz / qn) if qn > 0.0 else (0.0, 0.0, 0.0)
    un = math.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = (ux / un, uy / un, uz / un) if un > 0.0 else (0.0, 0.0, 0.0)
    mx, my, mz = sx + ux, sy + uy, sz + uz
    mn = math.sqrt(mx * mx + my * my + mz * mz)
    mx, my, mz = (mx / mn, my / mn, mz / mn) if mn > 1e-9 else (0.0, 0.0, 0.0)
    if qn <= r:  # reduced by J·dt: to zero, not beyond
        sx, sy, sz = sx * qn / r, sy * qn / r, sz * qn / r
    for dx, dy, dz in ((sx, sy, sz), (ux, uy, uz), (mx, my, mz)):
        if dx == dy == dz == 0.0:
            continue
        cx, cy, cz = qx + dx * r, qy + dy * r, qz + dz * r
        e, hard, _ = _joint_excess(joints, age, px, py, pz, cx, cy, cz, dt, V, A, J)
        if (hard, e) < (best_hard, best):
            best, best_hard, bx, by, bz = e, hard, cx, cy, cz
    if best > 0.0:
        return bx, by, bz
    ex, ey, ez = ax - bx, ay - by, az - bz
    lo, hi = 0.0, 1.0
    for _ in range(_BISECTION_STEPS // 2):
        mid = 0.5 * (lo + hi)
        e, _, _ = _joint_excess(joints, age, px, py, pz, bx + mid * ex, by + mid * ey,
                                bz + mid * ez, dt, V, A, J)
        if e <= 0.0:
            lo = mid
        else:
            hi = mid
    return bx + lo * ex, by + lo * ey, bz + lo * ez


def _joints_within(joints: tuple[JointRow, ...], age: float, px: float, py: float, pz: float,
                   ax: float, ay: float, az: float, dt: float) -> bool:
    """Every joint within its rooms (`_joint_excess` ≤ 0 for the joints; the Cartesian norms
    are the stage before's): the per-tick test, with nothing computed beyond the verdict."""
    vx, vy, vz = px + ax * dt, py + ay * dt, pz + az * dt
    ahead = age + dt
    for r0, r1, r2, d0, d1, d2, n, nd, room_up, room_down, room_a, k in joints:
        r0, r1, r2 = r0 + d0 * age, r1 + d1 * age, r2 + d2 * age
        alpha = r0 * ax + r1 * ay + r2 * az + d0 * px + d1 * py + d2 * pz + nd
        if alpha > room_a or alpha < -room_a:
            return False
        w = r0 * vx + r1 * vy + r2 * vz + n + nd * ahead
        end = w + alpha * ((alpha if alpha > 0.0 else -alpha) * k + dt)
        if w > room_up or w < -room_down or end > room_up or end < -room_down:
            return False
    return True


def _joint_excess(joints: tuple[JointRow, ...], age: float, px: float, py: float, pz: float,
                  ax: float, ay: float, az: float, dt: float, V: float, A: float,
                  J: float) -> tuple[float, float, tuple[float, float, float]]:
    """(the largest relative excess over any room, ≤ 0 when acceleration a after command
    v_prev is viable; the largest over an acceleration room, joint or Cartesian, 0 when none
    is exceeded; the Cartesian direction that turns the offending joints back, Σ of
    -sign·R_i/|R_i|).

    Joint i accelerates by α = R_i·a + dR_i/dt·v_prev + ṅ_i and moves at
    w = R_i·(v_prev + a·dt) + n_i (n_i: what the robot's own resolution adds, extrapolated
    along its rate ṅ_i to the next command); the moving configuration keeps adding
    dR_i/dt·v even at a = 0, so viability is judged in
    joint space: |α| within the acceleration room, and w as well as w + α·(|α|/(2 J_i) + dt)
    within the velocity room, J_i = |R_i|·J/2 -- half the rate at which the guard can turn
    the joint's acceleration around, leaving the rest to other joints and to the configuration
    term's change; dt: one more tick of α, as the discrete brake runs on. The Cartesian norms
    count too: |a| within A and the velocity margin (`_velocity_margin`) within V."""
    vx, vy, vz = px + ax * dt, py + ay * dt, pz + az * dt
    ux = uy = uz = 0.0
    hard = math.sqrt(ax * ax + ay * ay + az * az) / A - 1.0
    worst = max(hard, _velocity_margin(px, py, pz, ax, ay, az, dt, J) / V - 1.0)
    ahead = age + dt
    for r0, r1, r2, d0, d1, d2, n, nd, room_up, room_down, room_a, k in joints:
        r0, r1, r2 = r0 + d0 * age, r1 + d1 * age, r2 + d2 * age
        alpha = r0 * ax + r1 * ay + r2 * az + d0 * px + d1 * py + d2 * pz + nd
        w = r0 * vx + r1 * vy + r2 * vz + n + nd * ahead
        end = w + alpha * (abs(alpha) * k + dt)
        over_a = abs(alpha) / room_a - 1.0
        over_v = max(_over(w, room_up, room_down), _over(end, room_up, room_down))
        if over_a > 0.0 or over_v > 0.0:
            sign_of = alpha if over_a >= over_v else (end if abs(end) > abs(w) else w)
            f = k * J if sign_of > 0.0 else -k * J  # 1/|R_i|, signed
            ux -= r0 * f
            uy -= r1 * f
            uz -= r2 * f
        worst = max(worst, over_a, over_v)
        hard = max(hard, over_a)
    return worst, max(hard, 0.0), (ux, uy, uz)


def _over(w: float, room_up: float, room_down: float) -> float:
    """Relative excess of joint velocity `w` over its room in its direction (≤ 0 within): the
    room's share of the joint's velocity room scale when a room is 0 (at a position limit)."""
    room = room_up if w > 0.0 else room_down
    return (abs(w) - room) / max(room, 1e-3)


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
