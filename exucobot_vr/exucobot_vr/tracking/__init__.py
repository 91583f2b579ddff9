"""The VR tracking chain (thesis §4.3): VR base -> hand-held controller in its mounting station ->
robot base -> end effector -> MBS origin, and the hand tracker -> hand model. ROS-free."""

from exucobot_vr.tracking.rigid_transform import RigidTransform
from exucobot_vr.tracking.tracking_chain import TrackingChain
from exucobot_vr.tracking.tracking_config import THESIS_REMAP_VR_ROBOTBASE, TrackingConfig

__all__ = ["THESIS_REMAP_VR_ROBOTBASE", "RigidTransform", "TrackingChain", "TrackingConfig"]
