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

First order only: these bounds ignore the joint motion the changing Jacobian adds (dJ⁺/dt · v)
and the mock's null-space pull; a caller keeps a margin for both.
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
    row_norms = np.linalg.norm(translation_rows, axis=1)
    joints = profile.joints
    bounds = []
    for limits, cartesian in ((joints.dq_max_rad_s, profile.translation_velocity_m_s),
                              (joints.ddq_max_rad_s2, profile.translation_acceleration_m_s2),
                              (joints.dddq_max_rad_s3, profile.translation_jerk_m_s3)):
        per_joint = np.asarray(limits, dtype=float) / np.maximum(row_norms, 1e-12)
        bounds.append(min(float(per_joint.min()), cartesian))
    ddq = np.asarray(joints.ddq_max_rad_s2, dtype=float)
    per_axis = ddq[:, None] / np.maximum(np.abs(translation_rows), 1e-12)  # (7, 3)
    axis = np.minimum(per_axis.min(axis=0), profile.translation_acceleration_m_s2)
    acceleration_per_joint = ddq / np.maximum(row_norms, 1e-12)
    limiting = (int(np.argmin(acceleration_per_joint)) + 1
                if acceleration_per_joint.min() < profile.translation_acceleration_m_s2 else 0)
    return TranslationEnvelope(bounds[0], bounds[1], bounds[2],
                               (float(axis[0]), float(axis[1]), float(axis[2])), limiting)
