"""Per-robot motion limits (Franka control-parameter documentation), one frozen value per robot.

Cartesian limits apply to the Euclidean norm of the translational and of the rotational part of
the commanded end-effector twist, judged by the robot as backward-Euler differences of
consecutive 1 ms commands (libfranka's own rate limiter treats them as norms too).
Joint values are listed in joint order 1..7, in rad, rad/s, rad/s², rad/s³.

Sources:
- Panda: https://frankaemika.github.io/docs/control_parameters.html#limits-for-panda
- FR3: https://frankaemika.github.io/docs/control_parameters.html#limits-for-franka-research-3
  (joint velocity limits are the documented FR3 maxima; the FR3 also has position-dependent
  velocity limits that this table does not model).
"""

from __future__ import annotations

from dataclasses import dataclass

from exucobot_bridge.errors import ExucobotBridgeError

Vector7 = tuple[float, float, float, float, float, float, float]


class UnknownRobotError(ExucobotBridgeError, KeyError):
    """No limit profile exists under the requested robot name."""

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return str(self.args[0]) if self.args else ""


@dataclass(frozen=True)
class JointLimits:
    """Joint-space limits of a 7-axis arm (tuples of 7, joint order 1..7)."""

    q_min_rad: Vector7
    q_max_rad: Vector7
    dq_max_rad_s: Vector7
    ddq_max_rad_s2: Vector7
    dddq_max_rad_s3: Vector7


@dataclass(frozen=True)
class LimitProfile:
    """Cartesian and joint limits of one robot model.

    Translation limits in m/s, m/s², m/s³; rotation limits in rad/s, rad/s², rad/s³; all
    apply to the norm of the 3-vector. `reach_m` is the nominal reach from the shoulder.
    """

    name: str
    translation_velocity_m_s: float
    translation_acceleration_m_s2: float
    translation_jerk_m_s3: float
    rotation_velocity_rad_s: float
    rotation_acceleration_rad_s2: float
    rotation_jerk_rad_s3: float
    joints: JointLimits
    reach_m: float = 0.855


PANDA = LimitProfile(
    name="panda",
    translation_velocity_m_s=1.7,
    translation_acceleration_m_s2=13.0,
    translation_jerk_m_s3=6500.0,
    rotation_velocity_rad_s=2.5,
    rotation_acceleration_rad_s2=25.0,
    rotation_jerk_rad_s3=12500.0,
    joints=JointLimits(
        q_min_rad=(-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973),
        q_max_rad=(2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973),
        dq_max_rad_s=(2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61),
        ddq_max_rad_s2=(15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0),
        dddq_max_rad_s3=(7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0),
    ),
    reach_m=0.855,
)

FR3 = LimitProfile(
    name="fr3",
    translation_velocity_m_s=3.0,
    translation_acceleration_m_s2=9.0,
    translation_jerk_m_s3=4500.0,
    rotation_velocity_rad_s=2.5,
    rotation_acceleration_rad_s2=17.0,
    rotation_jerk_rad_s3=8500.0,
    joints=JointLimits(
        q_min_rad=(-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159),
        q_max_rad=(2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159),
        dq_max_rad_s=(2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26),
        ddq_max_rad_s2=(10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0),
        dddq_max_rad_s3=(5000.0, 5000.0, 5000.0, 5000.0, 5000.0, 5000.0, 5000.0),
    ),
    reach_m=0.855,
)

PROFILES: dict[str, LimitProfile] = {PANDA.name: PANDA, FR3.name: FR3}


def profile_for(name: str) -> LimitProfile:
    """Return the limit profile of robot `name` (case-insensitive: 'panda' or 'fr3')."""
    try:
        return PROFILES[name.strip().lower()]
    except KeyError:
        choices = ", ".join(sorted(PROFILES))
        raise UnknownRobotError(f"unknown robot {name!r}; choose one of: {choices}") from None
