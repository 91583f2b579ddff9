"""The robot's joint limits as limits on the end effector's translation, at the commanded
configuration (libfranka's q_d, where the robot resolves a Cartesian command): what the limit
guard judges every command against (issue 13 item 1).

A command that keeps the orientation moves the joints by dq = R v, R the translation columns
of the Jacobian's damped pseudo-inverse (7x3, rad per m; as the mock Panda resolves commands).
The robot differentiates the joint commands like the Cartesian ones, so from one tick to the
next joint i accelerates by

    ddq_i = R_i · a + c_i,      c_i = (dR/dt · v)_i,

with a the Cartesian acceleration of the command and c_i what the moving configuration adds
at the commanded velocity v. Over the set of commands, joint velocity and acceleration are
linear in v and a: the feasible commands are convex polytopes, which the guard intersects with
the Cartesian norm balls (trajectory/limit_guard.py). A map holds R, dR/dt and the rooms
margin · limit per joint; it is rebuilt every few ticks from the commanded joints (a Jacobian
and its time variation; the guard extrapolates R along dR/dt in between), and `margin` (< 1)
covers what that leaves out.

The robot resolves a command with motion of its own besides R v: the mock pulls the
redundant joint towards its home configuration through the null space, and a real robot's
inverse kinematics does what it does. The map measures it: from the commanded joints of the
last two ticks, the joint velocity the last command gave, less R v, projected on the null
space of the Jacobian (`offset_velocity_rad_s`; a part that moves the end effector is the
robot not yet following, as with franky-sim, whose commanded joints are its measured ones),
and its change since the last map (`offset_rate_rad_s2`). The guard adds both to each
joint's velocity and acceleration, and dR/dt is taken along the joints' actual motion. Far
from home the mock's pull is a tenth of a joint's velocity limit, as much as the margin:
without it the guard understated joint accelerations by about 10 % (the 10-link chain
pushed with 5 N along y ended in joint 4's acceleration error).

Joint 4 is kept ELBOW_STRETCH_MARGIN_RAD from the stretched elbow like a position limit
(below).

Joint positions are bounded through the velocity rooms: towards each end of its range a joint
may move only as fast as it can still stop before it, POSITION_BUFFER_RAD short of the limit,
when it keeps that speed until the next map and then brakes at POSITION_BRAKE_SHARE of its
acceleration room (`_stopping_speed`). So
the rooms are asymmetric (`velocity_room_up_rad_s`, `velocity_room_down_rad_s`); the guard
judges the joint velocity against them, and its viability rule brakes along the curve as the
joint approaches the limit (the robot's `joint_position_limits_violation` judges the commanded
configuration of the next tick).

Joint jerk is bounded through the Cartesian jerk norm: the map's `jerk_m_s3` is the largest
norm no joint can turn into more than margin · its jerk limit (the worst direction). The same
worst-direction norms of velocity and acceleration (`velocity_m_s`, `acceleration_m_s2`) are
what planners that split one norm budget over the axes (stop ramps, blends) may use; the
per-axis bounds (`axis_*`) are what a pursuit that plans each axis apart may use.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.kinematics.panda_kinematics import PandaKinematics
from exucobot_bridge.trajectory.limit_profiles import LimitProfile

Row = tuple[float, float, float]
POSITION_BUFFER_RAD = 0.02
"""How far from each end of its range a joint is brought to rest, rad (Panda: 0.0175 rad of
slack are inside the datasheet's range; the robot refuses the limit itself)."""
POSITION_BRAKE_SHARE = 0.5
"""Share of a joint's acceleration room it brakes with towards a position limit: the rest is
left to the configuration term and to the jerk-limited build-up of the braking."""

ELBOW_STRETCH_MARGIN_RAD = 0.25
"""How far joint 4 is kept from the stretched elbow (`PandaKinematics.elbow_stretched_q4_rad`),
rad, on the side it is on: there the arm's reach ends, and with the orientation kept the joint
rates of a translation grow without bound (the Jacobian's smallest singular value is about
0.14 m/rad times the distance). It costs about 4 mm of the wrist's reach (the reach is flat at
the stretch: it falls with the square of the distance)."""


def _stopping_speed(distance_rad: float, brake_rad_s2: float, reaction_s: float) -> float:
    """The speed from which a joint `distance_rad` from its limit still stops before it when
    it keeps that speed for `reaction_s` (until the next map) and then brakes at
    `brake_rad_s2`: v·τ + v²/(2a) = d. Near the limit it is d/τ, so the joint comes to rest
    there without a last step in its speed."""
    if distance_rad <= 0.0:
        return 0.0
    a, tau = brake_rad_s2, reaction_s
    return a * tau * (math.sqrt(1.0 + 2.0 * distance_rad / (a * tau * tau)) - 1.0)


@dataclass(frozen=True)
class JointRateMap:
    """Joint limits mapped to end-effector translation at one configuration.

    rows: the 7 rows R_i of the translation columns of the damped pseudo-inverse, rad/m.
    row_rates: dR_i/dt along the commanded joint velocity, rad/(m·s).
    velocity_room_rad_s, acceleration_room_rad_s2: margin × each joint's limit.
    velocity_room_up_rad_s, velocity_room_down_rad_s: how fast each joint may move towards the
    upper and the lower end of its range (the velocity room, less near the end: see the module
    docstring), rad/s, ≥ 0.
    offset_velocity_rad_s, offset_rate_rad_s2: what the robot's own resolution of the command
    adds to R v (its null-space motion, its own damping), measured from the commanded joints
    of the last two ticks, and how fast that changes between maps (0 until two maps were
    measured).
    velocity_m_s, acceleration_m_s2, jerk_m_s3: the largest translation norms no joint turns
    into more than its room (acceleration: at the velocity the map was built for), capped by
    the Cartesian limits given.
    axis_velocity_m_s, axis_acceleration_m_s2: the same along each base axis alone.
    """

    rows: tuple[Row, ...]
    row_rates: tuple[Row, ...]
    velocity_room_rad_s: tuple[float, ...]
    acceleration_room_rad_s2: tuple[float, ...]
    velocity_m_s: float
    acceleration_m_s2: float
    jerk_m_s3: float
    axis_velocity_m_s: Row
    axis_acceleration_m_s2: Row
    velocity_room_up_rad_s: tuple[float, ...]
    velocity_room_down_rad_s: tuple[float, ...]
    offset_velocity_rad_s: tuple[float, ...]
    offset_rate_rad_s2: tuple[float, ...]

    @property
    def near_position_limits(self) -> bool:
        """A joint's position limit narrows its velocity room in one direction."""
        return any(min(up, down) < room for up, down, room in zip(
            self.velocity_room_up_rad_s, self.velocity_room_down_rad_s,
            self.velocity_room_rad_s, strict=True))


class JointRateMapper:
    """Builds `JointRateMap`s from the commanded joints for one robot.

    caps_m_s, caps_m_s2, caps_m_s3: Cartesian translation caps (the robot's own limits, or a
    user's narrower envelope); margin in (0, 1]: the share of each joint limit to play within.
    """

    def __init__(self, kinematics: PandaKinematics, profile: LimitProfile, margin: float,
                 caps: tuple[float, float, float], damping: float = 1e-3,
                 horizon_s: float = 0.01) -> None:
        if not 0.0 < margin <= 1.0:
            raise ConfigError(f"joint limit margin must be in (0, 1], got {margin!r}")
        self._kin = kinematics
        joints = profile.joints
        self._velocity_room = margin * np.asarray(joints.dq_max_rad_s, dtype=float)
        self._acceleration_room = margin * np.asarray(joints.ddq_max_rad_s2, dtype=float)
        self._jerk_room = margin * np.asarray(joints.dddq_max_rad_s3, dtype=float)
        self._caps = caps
        self._damping = damping
        self.margin = margin
        self._velocity_room_tuple = tuple(self._velocity_room.tolist())
        self._acceleration_room_tuple = tuple(self._acceleration_room.tolist())
        self._jerk_room_tuple = tuple(self._jerk_room.tolist())
        self._q_min = tuple(float(x) + POSITION_BUFFER_RAD for x in joints.q_min_rad)
        self._q_max = tuple(float(x) - POSITION_BUFFER_RAD for x in joints.q_max_rad)
        self._stretched_q4 = kinematics.elbow_stretched_q4_rad
        self._horizon_s = horizon_s
        """How long a map stands (the loop's joint_map_ticks), s: the joints travel meanwhile."""
        self._last_offset: tuple[int, list[float]] | None = None  # (time_ns, rad/s)
        self._zeros = (0.0,) * len(self._velocity_room_tuple)

    def update(self, q_rad: np.ndarray, velocity_base_m_s: Sequence[float] | np.ndarray,
               joint_velocity_rad_s: np.ndarray | None = None,
               time_ns: int | None = None) -> JointRateMap:
        """The map at joints `q_rad` for a command moving at `velocity_base_m_s` (m/s): R
        changes along the joint velocity that command maps to, and the acceleration bounds
        leave room for its configuration term.

        joint_velocity_rad_s: the commanded joints' velocity that command gave (their
        difference over the last tick), if known; what it has beyond R v is the map's offset,
        and its change since the last map at `time_ns` (robot time) the offset's rate. None:
        no offset, and the next one has no rate."""
        v = np.asarray(velocity_base_m_s, dtype=float)
        # R changes along the joint velocity the robot commands (R v), not the measured one,
        # which lags it: while braking, the lag overstated the term, which opposes the brake
        # (and along the robot's own share of it, where its joint velocity is known)
        rows, rates = self._kin.translation_rows_and_rates(q_rad, v, self._damping,
                                                           joint_velocity_rad_s)
        # the rest on 7x3 Python floats: numpy's per-call overhead was most of the update
        row_list, rate_list = rows.tolist(), rates.tolist()
        vx, vy, vz = float(v[0]), float(v[1]), float(v[2])
        cap_v, cap_a, cap_j = self._caps
        axis_v, axis_a = [cap_v] * 3, [cap_a] * 3
        worst_v, worst_a, worst_j = cap_v, cap_a, cap_j
        for r, d, room_v, room_a, room_j in zip(row_list, rate_list, self._velocity_room_tuple,
                                                self._acceleration_room_tuple,
                                                self._jerk_room_tuple, strict=True):
            # what the moving configuration adds at v takes its share of the room
            room = max(room_a - abs(d[0] * vx + d[1] * vy + d[2] * vz), 0.0)
            norm = max(math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 1e-12)
            worst_v = min(worst_v, room_v / norm)
            worst_a = min(worst_a, room / norm)
            worst_j = min(worst_j, room_j / norm)
            for k in range(3):
                magnitude = max(abs(r[k]), 1e-12)
                axis_v[k] = min(axis_v[k], room_v / magnitude)
                axis_a[k] = min(axis_a[k], room / magnitude)
        offset, offset_rate = self._offset(row_list, (vx, vy, vz), joint_velocity_rad_s,
                                           time_ns)
        up, down = [], []
        tau = self._horizon_s
        q_min, q_max = self._position_range(float(q_rad[3]))
        for i, (room_v, room_a) in enumerate(zip(self._velocity_room_tuple,
                                                 self._acceleration_room_tuple, strict=True)):
            q = float(q_rad[i])
            brake = POSITION_BRAKE_SHARE * room_a
            up.append(min(room_v, _stopping_speed(q_max[i] - q, brake, tau)))
            down.append(min(room_v, _stopping_speed(q - q_min[i], brake, tau)))
        return JointRateMap(
            rows=tuple((r[0], r[1], r[2]) for r in row_list),
            row_rates=tuple((d[0], d[1], d[2]) for d in rate_list),
            velocity_room_rad_s=self._velocity_room_tuple,
            acceleration_room_rad_s2=self._acceleration_room_tuple,
            velocity_m_s=worst_v,
            acceleration_m_s2=worst_a,
            jerk_m_s3=worst_j,
            axis_velocity_m_s=(axis_v[0], axis_v[1], axis_v[2]),
            axis_acceleration_m_s2=(axis_a[0], axis_a[1], axis_a[2]),
            velocity_room_up_rad_s=tuple(up),
            velocity_room_down_rad_s=tuple(down),
            offset_velocity_rad_s=offset,
            offset_rate_rad_s2=offset_rate,
        )

    def _offset(self, rows: list[list[float]], v: tuple[float, float, float],
                joint_velocity_rad_s: np.ndarray | None,
                time_ns: int | None) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(joint velocity − R v, its rate since the last map's): the part of the robot's
        joint motion the rows do not predict. Its rate counts only over at most 50 ms."""
        if joint_velocity_rad_s is None or time_ns is None:
            self._last_offset = None
            return self._zeros, self._zeros
        vx, vy, vz = v
        beyond = np.asarray([float(w) - (r[0] * vx + r[1] * vy + r[2] * vz)
                             for w, r in zip(joint_velocity_rad_s.tolist(), rows, strict=True)])
        # only what moves no end effector (its null space): a part that does is the robot
        # not (yet) following the command, as with a simulator that reports its measured
        # joints as the commanded ones, and the next commands are judged without it
        jacobian = self._kin.jacobian()
        task = jacobian @ beyond
        offset = (beyond - self._kin.damped_pinv(self._damping) @ task).tolist()
        last, self._last_offset = self._last_offset, (time_ns, offset)
        if last is None or not 0 < time_ns - last[0] <= 50_000_000:
            return tuple(offset), self._zeros
        scale = 1e9 / (time_ns - last[0])
        return tuple(offset), tuple((n - m) * scale for n, m in zip(offset, last[1],
                                                                   strict=True))

    def _position_range(self, q4_rad: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The joint ranges the rooms keep to (buffered ends), joint 4's narrowed on its side
        of the stretched elbow by ELBOW_STRETCH_MARGIN_RAD."""
        stretched = self._stretched_q4
        if q4_rad <= stretched:
            q_max = list(self._q_max)
            q_max[3] = min(q_max[3], stretched - ELBOW_STRETCH_MARGIN_RAD)
            return self._q_min, tuple(q_max)
        q_min = list(self._q_min)
        q_min[3] = max(q_min[3], stretched + ELBOW_STRETCH_MARGIN_RAD)
        return tuple(q_min), self._q_max
