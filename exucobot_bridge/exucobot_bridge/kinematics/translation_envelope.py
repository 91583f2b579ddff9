"""How fast the end effector may translate at one configuration without a joint limit: the
robot's joint velocity, acceleration and jerk limits mapped through the Jacobian.

A Cartesian command that keeps the orientation (the loop's three interactive axes) moves the
joints by dq = J⁺ [v; 0] (J⁺ the 7x6 pseudo-inverse of the end-effector Jacobian, as the mock
Panda resolves commands): each joint rate is the dot product of one row of the first three
columns of J⁺ with v. Over every direction of v with |v| ≤ V, joint j moves at most
|row_j| · V, so the largest norm V that keeps every joint within its limit is

    V = min_j  dq_max_j / |row_j|          (the same for acceleration and jerk limits)

— the *worst direction* bound, which the loop's guard can use as it limits norms. The
direction-wise bounds (`along_axis`) say how much more a single axis allows.

First order only: these bounds ignore the joint acceleration the changing Jacobian adds
(dJ⁺/dt · v, which grows with the square of the speed; benchmarks/bench_limit_map.py measures
its share of the joint limits) and the mock's null-space pull. They bound velocity exactly;
for acceleration and jerk a caller must budget for both before playing at these values.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exucobot_bridge.kinematics.panda_kinematics import PandaKinematics
from exucobot_bridge.trajectory.limit_profiles import LimitProfile


@dataclass(frozen=True)
class TranslationEnvelope:
    """Worst-direction translation limits at one configuration (first order), and which joint
    bounds them.

    velocity_m_s, acceleration_m_s2, jerk_m_s3: largest norms of the end-effector translation
    rate for which no joint exceeds its limit, capped by the robot's Cartesian limits.
    axis_acceleration_m_s2: (x, y, z) the same acceleration bound along each base axis alone.
    limiting_joint: 1-based joint that bounds the acceleration (0: the Cartesian limit does).
    """

    velocity_m_s: float
    acceleration_m_s2: float
    jerk_m_s3: float
    axis_acceleration_m_s2: tuple[float, float, float]
    limiting_joint: int


def translation_envelope(kinematics: PandaKinematics, profile: LimitProfile,
                         damping: float = 1e-3) -> TranslationEnvelope:
    """The envelope at the configuration of `kinematics`' last `update(q)`.

    damping: damping of the pseudo-inverse, as the robot model resolves commands (mock Panda).
    """
    translation_rows = kinematics.damped_pinv(damping)[:, :3]  # (7, 3) rad per m
    inverse_norms = 1.0 / np.maximum(np.linalg.norm(translation_rows, axis=1), 1e-12)
    joints = profile.joints
    velocity = min(float((_array(joints.dq_max_rad_s) * inverse_norms).min()),
                   profile.translation_velocity_m_s)
    per_joint = _array(joints.ddq_max_rad_s2) * inverse_norms
    acceleration = min(float(per_joint.min()), profile.translation_acceleration_m_s2)
    jerk = min(float((_array(joints.dddq_max_rad_s3) * inverse_norms).min()),
               profile.translation_jerk_m_s3)
    per_axis = _array(joints.ddq_max_rad_s2)[:, None] / np.maximum(
        np.abs(translation_rows), 1e-12)  # (7, 3)
    axis = np.minimum(per_axis.min(axis=0), profile.translation_acceleration_m_s2)
    limiting = (int(np.argmin(per_joint)) + 1
                if per_joint.min() < profile.translation_acceleration_m_s2 else 0)
    return TranslationEnvelope(velocity, acceleration, jerk,
                               (float(axis[0]), float(axis[1]), float(axis[2])), limiting)


def _array(values: tuple[float, ...]) -> np.ndarray:
    return np.asarray(values, dtype=float)
