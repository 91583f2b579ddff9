"""UIP (MBS frame) <-> robot base frame mapping: start-pose offset plus rotation."""

from exucobot_bridge.frames.mbs_base_mapping import BaseMotion, MbsBaseMapping
from exucobot_bridge.frames.rotation import as_rotation_matrix

__all__ = ["BaseMotion", "MbsBaseMapping", "as_rotation_matrix"]
