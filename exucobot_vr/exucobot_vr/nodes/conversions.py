"""The one module of exucobot_vr that converts messages into core types."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState

from exucobot_bridge.model import SystemStateArrays
from exucobot_interfaces.msg import MbsState
from exucobot_vr.tracking.rigid_transform import RigidTransform

PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))


def stamp_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def state_from_msg(msg: MbsState) -> SystemStateArrays:
    return SystemStateArrays.from_arrays(ode2=msg.ode2, ode2_t=msg.ode2_t, ode1=msg.ode1,
                                         algebraic=msg.algebraic, data=msg.data,
                                         sim_time_s=msg.sim_time)


def pose_from_msg(msg: PoseStamped) -> RigidTransform:
    p, q = msg.pose.position, msg.pose.orientation
    return RigidTransform.from_quaternion([p.x, p.y, p.z], [q.x, q.y, q.z, q.w])


def pose_to_msg(T: RigidTransform, stamp_ns: int, frame_id: str) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp = Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
    msg.header.frame_id = frame_id
    x, y, z = (float(v) for v in T.translation_m)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
    qx, qy, qz, qw = (float(v) for v in T.quaternion_xyzw())
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = qx, qy, qz, qw
    return msg


def joint_positions_from_msg(msg: JointState) -> np.ndarray | None:
    """The 7 Panda joint positions (rad) in joint order, None if one is missing."""
    index = {name: i for i, name in enumerate(msg.name)}
    if not all(name in index for name in PANDA_JOINTS) or len(msg.position) < len(msg.name):
        return None
    return np.array([msg.position[index[name]] for name in PANDA_JOINTS], dtype=float)
