"""libfranka's robot state → `RobotState`, for both bindings (pylibfranka and panda-py).

Both expose franka::RobotState with the same member names: `q`, `dq`, `O_T_EE` (4×4 homogeneous
transform of the EE frame in the base frame, column-major, 16 values), `O_F_ext_hat_K` (the
estimated external wrench on the stiffness frame K, expressed in the base frame: the effort the
robot applies to compensate, i.e. minus the user's push — exactly `RobotState.wrench_ext_base`),
`robot_mode` (franka::RobotMode), `current_errors` / `last_motion_errors` (franka::Errors,
boolean members named like the Franka errors), `control_command_success_rate` and `time`
(franka::Duration since the robot started).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from exucobot_bridge.frames.rotation import quaternion_xyzw
from exucobot_bridge.read_only import read_only_copy
from exucobot_bridge.robot.backend import FRANKA_ERROR_NAMES, RobotState

# franka::RobotMode member names (both bindings: 'Move' / 'kMove') → RobotState.robot_mode.
_MODES = {"other": "other", "idle": "idle", "move": "move", "guiding": "other",
          "reflex": "reflex", "userstopped": "user_stopped",
          "automaticerrorrecovery": "other"}


def mode_name(mode: Any) -> str:
    """'idle' | 'move' | 'reflex' | 'user_stopped' | 'other' of a franka::RobotMode value."""
    name = str(getattr(mode, "name", mode)).split(".")[-1].lower()
    if name.startswith("k") and name[1:] in _MODES:
        name = name[1:]
    return _MODES.get(name, "other")


def error_names(errors: Any) -> list[str]:
    """The names of the flags set in a franka::Errors value (empty if none or None)."""
    if errors is None or not bool(errors):
        return []
    flags = [n for n in dir(errors)
             if not n.startswith("_") and getattr(errors, n, None) is True]
    # the errors this project names by constant first, then the rest alphabetically
    names = sorted(flags, key=lambda n: (n not in FRANKA_ERROR_NAMES, n))
    if names:
        return names
    text = str(errors).strip().strip("[]")  # a binding without boolean members
    return [part.strip().strip("'\"") for part in text.split(",") if part.strip()] or ["unknown"]


def time_ns(duration: Any) -> int:
    """franka::Duration → integer ns (its resolution is 1 ms)."""
    to_msec = getattr(duration, "to_msec", None)
    if callable(to_msec):
        return int(to_msec()) * 1_000_000
    return round(float(duration.to_sec()) * 1e3) * 1_000_000


def robot_state(state: Any, error: str | None = None) -> RobotState:
    """Convert one franka::RobotState. `error`: the error that stopped the motion, if known;
    otherwise the first of `current_errors`, then of `last_motion_errors` while in reflex."""
    pose = np.array(state.O_T_EE, dtype=float).reshape(4, 4, order="F")
    mode = mode_name(state.robot_mode)
    if error is None:
        names = error_names(state.current_errors)
        if not names and mode == "reflex":
            names = error_names(state.last_motion_errors)
        error = names[0] if names else None
    return RobotState(
        time_ns=time_ns(state.time),
        q_rad=read_only_copy(state.q),
        dq_rad_s=read_only_copy(state.dq),
        position_base_m=read_only_copy(pose[:3, 3]),
        orientation_base_xyzw=read_only_copy(quaternion_xyzw(pose[:3, :3])),
        wrench_ext_base=read_only_copy(state.O_F_ext_hat_K),
        robot_mode=mode,
        error=error,
        control_command_success_rate=float(state.control_command_success_rate),
        q_d_rad=read_only_copy(state.q_d) if hasattr(state, "q_d") else None,
    )
