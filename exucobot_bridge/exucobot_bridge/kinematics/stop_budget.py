"""How hard a stop may brake at the present configuration without a joint limit: the robot's
joint acceleration limits mapped through the Jacobian, with the term the moving configuration
adds, for the per-axis shares the stop ramp plans with.

The stop ramp (trajectory/delay_policy.py, `RuckigPlanner.ramp_to_zero`) gives each base axis
a share w_k of one norm budget A: every Cartesian acceleration it plays has |x_k| ≤ A·w_k. A
command that keeps the orientation moves the joints by dq = R v with R the translation columns
of the Jacobian's pseudo-inverse (as the mock Panda resolves commands), so joint i accelerates
by

    ddq_i = R_i · x + c_i,      |R_i · x| ≤ A · Σ_k |R_ik| w_k,

where c_i = (dR/dt · v)_i is what the changing configuration adds at the present end-effector
velocity v (it shrinks with the square of the speed as the stop goes on); dR/dt along the joint
motion R v, from Pinocchio's Jacobian time variation (`PandaKinematics.
translation_rows_and_rates`, the joint map's own). The largest A that
keeps every joint within `margin` of its limit L_i is

    A = min_i (margin · L_i − |c_i|) / Σ_k |R_ik| w_k

— exact at the configuration where the stop begins; `margin` (< 1) covers how far the
configuration moves during the stop (a few centimetres) and the null-space motion the model
ignores. Tests judge the result on the mock Panda, which checks every joint as the robot does.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.kinematics.panda_kinematics import PandaKinematics
from exucobot_bridge.trajectory.limit_profiles import LimitProfile


class JointLimitedStop:
    """The stop's norm acceleration budget at the configuration it is given (the loop gives the
    commanded joints), m/s².

    `acceleration_m_s2(...)` costs one Jacobian and its time variation (as one joint map
    update): it is meant to run once, when a stop begins, not every tick.
    """

    def __init__(self, kinematics: PandaKinematics, profile: LimitProfile, margin: float,
                 damping: float = 1e-3) -> None:
        if not 0.0 < margin <= 1.0:
            raise ConfigError(f"stop joint margin must be in (0, 1], got {margin!r}")
        self._kin = kinematics
        self._profile = profile
        self._budget = margin * np.asarray(profile.joints.ddq_max_rad_s2, dtype=float)
        self._damping = damping
        self.margin = margin

    def acceleration_m_s2(self, q_rad: np.ndarray, velocity_base_m_s: Sequence[float],
                          shares: Sequence[float]) -> float:
        """The largest norm budget A (m/s², at most the robot's Cartesian limit) for a stop
        whose per-axis accelerations are within A·shares, from end-effector velocity
        `velocity_base_m_s` at joints `q_rad`; 0.0 when no budget is left (the
        configuration's own term already uses the joint limits up)."""
        v = np.asarray(velocity_base_m_s, dtype=float)
        rows, rates = self._kin.translation_rows_and_rates(
            np.asarray(q_rad, dtype=float), v, self._damping)  # rad/m, rad/(m·s)
        configuration_term = np.abs(rates @ v)  # rad/s²
        per_unit = np.abs(rows) @ np.asarray(shares, dtype=float)  # rad/s² per m/s² of A
        room = self._budget - configuration_term
        if np.any(room <= 0.0):
            return 0.0
        bound = float(np.min(room / np.maximum(per_unit, 1e-12)))
        return min(bound, self._profile.translation_acceleration_m_s2)
