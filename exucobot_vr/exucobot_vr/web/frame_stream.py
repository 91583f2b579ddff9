"""FrameStream: what the web viewer's frame of each tick says (time passed in via the frame).

It numbers the frames, keeps the stale text from the frame clock's last stale change (the page
shows it as long as the view is stale), and places the MBS frame in the page's world: the VR
frame once the model is placed (``T_vr_mbs``), else MBS z up (the page's y).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from exucobot_vr.scene.frame_clock import Frame
from exucobot_vr.tracking.rigid_transform import RigidTransform
from exucobot_vr.web.viewer_messages import WORLD_FROM_MBS_UNPLACED, FrameContent

NO_STATE = -1


class FrameStream:
    def __init__(self) -> None:
        self._seq = 0
        self._stale_text = "no MbsState yet"

    def observe(self, frame: Frame[Any]) -> None:
        """Note a frame tick that sends nothing (no page connected): its stale change counts."""
        if frame.stale_change is not None:
            self._stale_text = frame.stale_change.text

    def content(self, frame: Frame[Any], sim_time_s: float,
                poses: Mapping[str, RigidTransform | None],
                T_vr_mbs: RigidTransform | None, T_vr_robotbase: RigidTransform,
                T_world_vr: RigidTransform | None = None) -> FrameContent:
        """The frame tick's content: ``frame`` from FrameClock.frame, the item poses (MBS
        frame) of the applied state, the placement (None before it), the robot base (VR) and
        the VR frame in the page's world (None: the world is the VR frame; a registration
        makes it the headset's space)."""
        self.observe(frame)
        self._seq += 1
        shown = frame.shown
        placed = T_vr_mbs is not None
        T_world_vr = RigidTransform.identity() if T_world_vr is None else T_world_vr
        return FrameContent(
            seq=self._seq, step=NO_STATE if shown is None else shown.step,
            stamp_ns=0 if shown is None else shown.stamp_ns, sim_time_s=sim_time_s,
            stale=frame.stale, stale_text=self._stale_text if frame.stale else "",
            poses=poses,
            world_from_mbs=(T_world_vr @ T_vr_mbs if T_vr_mbs is not None
                            else WORLD_FROM_MBS_UNPLACED),
            frames={"robot_base": T_world_vr @ T_vr_robotbase} if placed else {})
