from __future__ import annotations

import numpy as np

from exucobot_vr.scene.frame_clock import Frame, Shown, StaleChange
from exucobot_vr.tracking.rigid_transform import RigidTransform
from exucobot_vr.web.frame_stream import FrameStream

BASE_VR = RigidTransform(np.array([[-1.0, 0, 0], [0, 0, 1], [0, 1, 0]]), np.array([2.0, 0.5, 0]))


def _frame(stale: bool, change: StaleChange | None = None,
           shown: Shown | None = None) -> Frame[object]:
    return Frame(index=0, frame_ns=0, apply=None, shown=shown, stale=stale,
                 stale_change=change, missed_frames=0)


def test_before_the_first_state_a_frame_is_stale_with_no_step_and_mbs_z_up() -> None:
    content = FrameStream().content(_frame(True), 0.0, {}, None, BASE_VR)
    assert (content.step, content.stale, content.stale_text) == (-1, True, "no MbsState yet")
    assert np.allclose(content.world_from_mbs.apply(np.array([0.0, 0.0, 1.0])), [0, 1, 0])
    assert content.frames == {}  # no robot base before the model is placed


def test_the_stale_text_lasts_as_long_as_the_view_is_stale_even_without_pages() -> None:
    stream = FrameStream()
    stream.observe(_frame(True, StaleChange(True, "no MbsState for 1.0 s", True)))  # no page
    later = stream.content(_frame(True), 0.0, {}, None, BASE_VR)
    assert later.stale_text == "no MbsState for 1.0 s" and later.seq == 1
    live = stream.content(_frame(False, StaleChange(False, "", False), Shown(7, 99, 100)), 0.1,
                          {}, None, BASE_VR)
    assert (live.stale, live.stale_text, live.step, live.stamp_ns) == (False, "", 7, 99)


def test_once_registered_the_world_is_the_headsets_space() -> None:
    T_vr_mbs = RigidTransform.from_translation([1.0, 2.0, 3.0])
    T_xr_vr = RigidTransform.from_translation([0.0, 0.0, -1.0])
    stream = FrameStream()
    placed = stream.content(_frame(False), 0.0, {}, T_vr_mbs, BASE_VR)
    assert np.allclose(placed.world_from_mbs.translation_m, [1, 2, 3])
    assert np.allclose(placed.frames["robot_base"].translation_m, [2.0, 0.5, 0.0])
    registered = stream.content(_frame(False), 0.0, {}, T_vr_mbs, BASE_VR, T_xr_vr)
    assert np.allclose(registered.world_from_mbs.translation_m, [1, 2, 2])
    assert np.allclose(registered.frames["robot_base"].translation_m, [2.0, 0.5, -1.0])
