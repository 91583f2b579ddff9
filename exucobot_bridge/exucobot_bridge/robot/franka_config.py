"""Configuration of the real Franka backends (`fr3` through pylibfranka, `panda` through panda-py).

Picklable and validated on construction (ConfigError names the field); it crosses to the loop
process inside `LoopConfig`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from exucobot_bridge.errors import ConfigError

REALTIME_CONFIGS = ("enforce", "ignore")
# franka_ros's franka_control_node.yaml defaults doubled, as the thesis did (§6.3: 20 N → 40 N).
DEFAULT_JOINT_TORQUE_THRESHOLDS_NM = (40.0, 40.0, 36.0, 36.0, 32.0, 28.0, 24.0)


@dataclass(frozen=True)
class FrankaConfig:
    """Attributes:
        robot_ip: the robot's (or the simulator's) FCI address, e.g. '172.16.0.2'; required.
        realtime_config: 'enforce' (libfranka refuses to run without a real-time kernel) or
            'ignore' (runs on a standard kernel — a simulator, or a robot at your own risk:
            the robot aborts the motion after 20 lost packets, `communication_constraints_
            violation`).
        collision_force_threshold_n: Cartesian collision threshold of each force axis, N; the
            robot stops with `cartesian_reflex` above it (thesis §6.3: 40, twice the default).
        collision_torque_threshold_nm: Cartesian collision threshold of each torque axis, N·m
            (50: twice franka_ros's 25).
        joint_torque_thresholds_nm: (7,) joint collision thresholds, N·m (`joint_reflex`).
        simulated_user_wrench: the robot reports no external wrench (franky-sim's O_F_ext_hat_K
            stays zero): subtract the user wrench of `/franka/user_wrench` and the scripted push
            from the reported estimate, like the mock does. For simulators only.
    """

    robot_ip: str = ""
    realtime_config: str = "enforce"
    collision_force_threshold_n: float = 40.0
    collision_torque_threshold_nm: float = 50.0
    joint_torque_thresholds_nm: tuple[float, ...] = DEFAULT_JOINT_TORQUE_THRESHOLDS_NM
    simulated_user_wrench: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.robot_ip, str):
            raise ConfigError(f"robot_ip={self.robot_ip!r} must be a string (an IP address)")
        if self.realtime_config not in REALTIME_CONFIGS:
            raise ConfigError(f"unknown realtime_config {self.realtime_config!r}; choose one of: "
                              f"{', '.join(REALTIME_CONFIGS)}")
        for name in ("collision_force_threshold_n", "collision_torque_threshold_nm"):
            value = getattr(self, name)
            if not isinstance(value, numbers.Real) or not math.isfinite(value) \
                    or not 0.0 < float(value) <= 200.0:
                raise ConfigError(f"{name}={value!r} must be in (0, 200]")
        torques = tuple(self.joint_torque_thresholds_nm)
        if len(torques) != 7 or not all(isinstance(t, numbers.Real) and math.isfinite(t)
                                        and 0.0 < float(t) <= 200.0 for t in torques):
            raise ConfigError(f"joint_torque_thresholds_nm={self.joint_torque_thresholds_nm!r} "
                              "must be 7 numbers in (0, 200] N·m")

    def require_ip(self, backend: str) -> str:
        """The robot IP, or ConfigError naming the parameter when it is empty."""
        if not self.robot_ip.strip():
            raise ConfigError(f"backend {backend!r} needs franka.robot_ip (the robot's FCI "
                              "address, or the address franky-sim prints)")
        return self.robot_ip.strip()

    @property
    def cartesian_thresholds(self) -> list[float]:
        """(6,) [N, N, N, N·m, N·m, N·m] in libfranka's order."""
        return [float(self.collision_force_threshold_n)] * 3 + \
            [float(self.collision_torque_threshold_nm)] * 3
