"""Panda arm kinematics behind one Pinocchio wrapper: FK, Jacobian, damped pseudo-inverse, checks.

The model is the Panda URDF shipped by the `example-robot-data` wheel, reduced to the seven arm
joints (the two finger joints are locked). In that URDF `panda_link8` is the Franka flange: 107 mm
from `panda_link7` along its z axis, same orientation. The end-effector frame used here ("EE") is
the flange frame moved `ee_offset_m` along the flange z axis — the thesis's knob is 60 mm from the
flange (thesis §6.2), which is what Franka Desk's end-effector setting holds. No gripper rotation
(Franka's hand adds -45° about z; the knob is rotationally symmetric and needs none).

Node code never touches `pin.Model` / `pin.Data`; everything goes through `PandaKinematics`.
"""

from __future__ import annotations

import math
import site
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
import pinocchio as pin

from exucobot_bridge.errors import ExucobotBridgeError
from exucobot_bridge.trajectory.limit_profiles import PANDA, LimitProfile

N_JOINTS = 7
EE_FRAME_NAME = "exucobot_ee"
FLANGE_FRAME_NAME = "panda_link8"
URDF_RELATIVE_PATH = Path("share/example-robot-data/robots/panda_description/urdf/panda.urdf")
FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
# Joint 2's axis passes through this point for every q: the "shoulder" the reach is measured from.
SHOULDER_BASE_M = np.array([0.0, 0.0, 0.333])
# Franka's "ready" pose (franka_ros / libfranka examples), used as home posture.
READY_Q_RAD = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])


class KinematicsError(ExucobotBridgeError):
    """The Panda model cannot be built or a kinematics input is malformed."""


def find_panda_urdf() -> Path:
    """Locate the Panda URDF of the `example-robot-data` wheel (cmeel prefix) or a system install.

    Raises:
        KinematicsError: naming every place that was searched.
    """
    bases: list[Path] = []
    try:
        from cmeel.consts import CMEEL_PREFIX  # the wheel's install prefix, "cmeel.prefix"
    except ImportError:  # cmeel is a build helper; the prefix name is stable
        CMEEL_PREFIX = "cmeel.prefix"
    site_dirs = [*site.getsitepackages(), site.getusersitepackages(), *sys.path]
    bases.extend(Path(d) / CMEEL_PREFIX for d in site_dirs if d)
    bases.append(Path(sys.prefix))
    candidates = [b / URDF_RELATIVE_PATH for b in bases]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    searched = ", ".join(sorted({str(c) for c in candidates}))
    raise KinematicsError(
        f"Panda URDF not found; install the 'example-robot-data' wheel. Searched: {searched}"
    )


@dataclass(frozen=True)
class JointCheck:
    """Joint-space judgement of one commanded Cartesian twist at one configuration.

    Attributes:
        dq_rad_s: (7,) joint velocity the damped pseudo-inverse maps the twist to, rad/s.
        velocity_ratio: max_i |dq_i| / dq_max_i (> 1 means a joint velocity limit is broken).
        velocity_ok: every |dq_i| <= dq_max_i.
        position_ok: q + dq * dt stays within [q_min, q_max].
        manipulability: Yoshikawa's sqrt(det(J J^T)) of the EE Jacobian (mixed units).
        near_singularity: manipulability below the configured threshold.
        reach_m: distance shoulder (joint 2 axis) to flange, m.
        reach_ok: reach_m <= the reach limit (855 mm for the Panda).
    """

    dq_rad_s: np.ndarray
    velocity_ratio: float
    velocity_ok: bool
    position_ok: bool
    manipulability: float
    near_singularity: bool
    reach_m: float
    reach_ok: bool

    @property
    def ok(self) -> bool:
        """All joint-space conditions hold."""
        return self.velocity_ok and self.position_ok and not self.near_singularity and self.reach_ok


def _elbow_stretched_q4_rad(model: pin.Model) -> float:
    """Joint 4's angle that puts the wrist (joint 5's origin) farthest from joint 2's origin,
    from the model's joint placements: the elbow's lever to the wrist points away from the
    shoulder. Joint 3 turns about an axis through joint 2's origin, so the distance depends on
    joint 4 alone."""
    placements = model.jointPlacements
    shoulder = (placements[3] * placements[4]).actInv(np.zeros(3))  # in joint 4's frame
    wrist = placements[5].translation
    angle = math.atan2(-shoulder[1], -shoulder[0]) - math.atan2(wrist[1], wrist[0])
    return (angle + math.pi) % math.tau - math.pi


class PandaKinematics:
    """Pinocchio model of the 7-joint Panda arm with a configurable end-effector offset.

    `update(q_rad)` recomputes, for that configuration only: the placement of every joint and of the
    EE and flange frames (forward kinematics) and the 6x7 EE Jacobian in LOCAL_WORLD_ALIGNED
    (origin at the EE, axes of the base frame; rows = [v_x, v_y, v_z, w_x, w_y, w_z]). Every other
    accessor reads what the last `update` computed; nothing is recomputed lazily.

    Args:
        ee_offset_m: EE distance from the flange along the flange z axis, m (thesis knob: 0.060).
        limits: joint position and velocity limits used by the checks.
        singularity_threshold: manipulability below which `near_singularity` is flagged.
        reach_limit_m: maximum shoulder-to-flange distance, m; None takes `limits.reach_m` (the
            Panda's datasheet reach, 855 mm, thesis §3.1).
        urdf_path: Panda URDF; found with `find_panda_urdf()` when None.
    """

    def __init__(
        self,
        ee_offset_m: float = 0.060,
        limits: LimitProfile = PANDA,
        singularity_threshold: float = 0.01,
        reach_limit_m: float | None = None,
        urdf_path: Path | None = None,
    ) -> None:
        if not np.isfinite(ee_offset_m) or not -0.5 <= ee_offset_m <= 0.5:
            raise KinematicsError(f"ee_offset_m={ee_offset_m!r} must be finite and within ±0.5 m")
        path = urdf_path if urdf_path is not None else find_panda_urdf()
        try:
            full = pin.buildModelFromUrdf(str(path))
            locked = [full.getJointId(name) for name in FINGER_JOINTS]
            model = pin.buildReducedModel(full, locked, pin.neutral(full))
        except (RuntimeError, ValueError) as exc:
            raise KinematicsError(f"cannot build the Panda model from {path}: {exc}") from exc
        if model.nq != N_JOINTS:
            raise KinematicsError(f"{path} gives {model.nq} joints after reduction, expected 7")
        flange = model.frames[model.getFrameId(FLANGE_FRAME_NAME)]
        ee_placement = flange.placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, ee_offset_m]))
        self._ee_id = model.addFrame(
            pin.Frame(EE_FRAME_NAME, flange.parentJoint, ee_placement, pin.FrameType.OP_FRAME)
        )
        self._flange_id = model.getFrameId(FLANGE_FRAME_NAME)
        self._model = model
        self._data = model.createData()
        self.ee_offset_m = float(ee_offset_m)
        self.limits = limits
        self.q_min_rad = np.asarray(limits.joints.q_min_rad, dtype=float)
        self.q_max_rad = np.asarray(limits.joints.q_max_rad, dtype=float)
        self.dq_max_rad_s = np.asarray(limits.joints.dq_max_rad_s, dtype=float)
        self.singularity_threshold = float(singularity_threshold)
        self.reach_limit_m = float(limits.reach_m if reach_limit_m is None else reach_limit_m)
        self._inv_dq_max = 1.0 / self.dq_max_rad_s
        self._q_mid = 0.5 * (self.q_max_rad + self.q_min_rad)
        self._q_half = 0.5 * (self.q_max_rad - self.q_min_rad)
        self._q = np.full(N_JOINTS, np.nan)
        self._jacobian = np.zeros((6, N_JOINTS))
        self.elbow_stretched_q4_rad = _elbow_stretched_q4_rad(model)
        """Joint 4's angle at which the upper arm and the forearm are in line (the joint-2
        origin, the elbow and the wrist on one line; about -0.467 rad on the Panda): the
        stretch singularity, where the arm's reach ends and the Jacobian loses rank whatever the
        other joints do."""
        self.update(READY_Q_RAD)

    # --- recomputation -------------------------------------------------------------------------

    def update(self, q_rad: np.ndarray) -> None:
        """Recompute joint/EE/flange placements and the EE Jacobian at `q_rad` (7,), rad."""
        q = np.asarray(q_rad, dtype=float)
        if q.shape != (N_JOINTS,):
            raise KinematicsError(f"q_rad must have shape (7,), got {q.shape}")
        model, data = self._model, self._data
        # computeFrameJacobian runs the joint forward kinematics itself; the frame placements
        # are then brought up to date from data.oMi.
        self._jacobian = pin.computeFrameJacobian(
            model, data, q, self._ee_id, pin.LOCAL_WORLD_ALIGNED
        )
        pin.updateFramePlacement(model, data, self._ee_id)
        pin.updateFramePlacement(model, data, self._flange_id)
        self._q = q.copy()

    # --- read-outs of the last update ----------------------------------------------------------

    @property
    def q_rad(self) -> np.ndarray:
        """(7,) configuration of the last `update`, rad (a copy)."""
        return self._q.copy()

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """EE pose in the base frame: (position_base_m (3,), rotation_base_ee (3, 3))."""
        placement = self._data.oMf[self._ee_id]
        return placement.translation.copy(), placement.rotation.copy()

    def ee_position_and_quaternion(self) -> tuple[np.ndarray, np.ndarray]:
        """EE pose in the base frame: (position_base_m (3,), quaternion x, y, z, w (4,)), the
        quaternion Eigen's of the rotation matrix (unit, sign as Eigen picks it); both views of
        one fresh array. Through `pin.SE3ToXYZQUAT`: eigenpy's `pin.Quaternion(rotation)`
        constructor leaks the quaternion it builds (80 B a call)."""
        xyzquat = pin.SE3ToXYZQUAT(self._data.oMf[self._ee_id])
        return xyzquat[:3], xyzquat[3:]

    def flange_position_base_m(self) -> np.ndarray:
        """(3,) flange (panda_link8) origin in the base frame, m."""
        return cast("np.ndarray", self._data.oMf[self._flange_id].translation.copy())

    def jacobian(self) -> np.ndarray:
        """(6, 7) EE Jacobian, LOCAL_WORLD_ALIGNED: twist_base = J @ dq (m/s, rad/s)."""
        return self._jacobian.copy()

    def manipulability(self) -> float:
        """Yoshikawa manipulability sqrt(det(J J^T)) at the last update."""
        jjt = self._jacobian @ self._jacobian.T
        return math.sqrt(max(float(np.linalg.det(jjt)), 0.0))

    def damped_pinv(self, damping: float) -> np.ndarray:
        """(7, 6) damped least-squares inverse J^T (J J^T + damping² I)^-1 at the last update."""
        jac = self._jacobian
        gram = jac @ jac.T
        gram.flat[::7] += damping * damping  # diagonal of the 6x6
        return np.linalg.solve(gram, jac).T

    def translation_rows_and_rates(self, q_rad: np.ndarray, velocity_base_m_s: np.ndarray,
                                   damping: float, joint_velocity_rad_s: np.ndarray | None = None
                                   ) -> tuple[np.ndarray, np.ndarray]:
        """(R, dR/dt): the translation columns (7, 3) of the damped pseudo-inverse
        J⁺ = Jᵀ (J Jᵀ + damping² I)⁻¹ at `q_rad`, rad/m, and their time derivative while the
        joints move at `joint_velocity_rad_s` (7,), by default R v for the translation
        velocity `velocity_base_m_s` (3,), rad/(m·s):
        dJ⁺/dt = J̇ᵀ G⁻¹ − J⁺ (J̇ Jᵀ + J J̇ᵀ) G⁻¹ with J̇ from Pinocchio's Jacobian time
        variation. Updates the wrapper to `q_rad` like `update` (its frame placements too)."""
        self.update(q_rad)
        model, data = self._model, self._data
        jac = self._jacobian
        gram = jac @ jac.T
        gram.flat[::7] += damping * damping
        gram_inv = np.linalg.inv(gram)
        pinv = jac.T @ gram_inv  # (7, 6)
        dq = (pinv[:, :3] @ np.asarray(velocity_base_m_s, dtype=float)
              if joint_velocity_rad_s is None else np.asarray(joint_velocity_rad_s, dtype=float))
        pin.computeJointJacobiansTimeVariation(model, data, self._q, dq)
        jac_dot = pin.getFrameJacobianTimeVariation(model, data, self._ee_id,
                                                    pin.LOCAL_WORLD_ALIGNED)
        pinv_dot = jac_dot.T @ gram_inv - pinv @ (jac_dot @ jac.T + jac @ jac_dot.T) @ gram_inv
        return pinv[:, :3], pinv_dot[:, :3]

    def joint_velocity_for(
        self,
        twist_base: np.ndarray,
        damping: float,
        nullspace_target_q: np.ndarray | None = None,
        nullspace_gain: float = 1.0,
    ) -> np.ndarray:
        """Joint velocity (7,) rad/s realising `twist_base` (6,) (m/s, rad/s) at the last update.

        dq = J⁺ twist + (I - J⁺ J) · gain · (q_target - q), with J⁺ the damped pseudo-inverse; the
        second term pulls the redundant joint toward `nullspace_target_q` (gain in 1/s) without
        (to first order) moving the EE.
        """
        jac = self._jacobian
        gram = jac @ jac.T
        gram.flat[::7] += damping * damping
        twist = np.asarray(twist_base, dtype=float)
        if nullspace_target_q is None or nullspace_gain == 0.0:
            return jac.T @ np.linalg.solve(gram, twist)
        # J⁺ twist + pull - J⁺ J pull = pull + J⁺ (twist - J pull): one solve instead of two
        pull = nullspace_gain * (np.asarray(nullspace_target_q, dtype=float) - self._q)
        return cast("np.ndarray", pull + jac.T @ np.linalg.solve(gram, twist - jac @ pull))

    def check_cartesian_velocity(
        self,
        q_rad: np.ndarray,
        twist_base: np.ndarray,
        dt_s: float = 0.001,
        damping: float = 1e-3,
    ) -> JointCheck:
        """Judge a commanded twist (6,) at `q_rad` (7,): joint velocity/position limits after
        `dt_s`, manipulability, reach. Calls `update(q_rad)` (the wrapper's state changes).
        """
        self.update(q_rad)
        jac = self._jacobian
        gram = jac @ jac.T
        manip = math.sqrt(max(float(np.linalg.det(gram)), 0.0))
        gram.flat[::7] += damping * damping  # diagonal of the 6x6
        dq = jac.T @ np.linalg.solve(gram, twist_base)
        ratio = float((np.abs(dq) * self._inv_dq_max).max())
        # |q + dq dt - mid| <= half-range, one comparison for both bounds
        position_ok = bool((np.abs(self._q + dq * dt_s - self._q_mid) <= self._q_half).all())
        offset = self._data.oMf[self._flange_id].translation - SHOULDER_BASE_M
        reach = math.sqrt(float(offset @ offset))
        return JointCheck(
            dq_rad_s=dq,
            velocity_ratio=ratio,
            velocity_ok=ratio <= 1.0,
            position_ok=position_ok,
            manipulability=manip,
            near_singularity=manip < self.singularity_threshold,
            reach_m=reach,
            reach_ok=reach <= self.reach_limit_m,
        )
