"""The mirror applies the simulation's state unchanged and refuses states of another model."""

from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.model import InteractiveModel
from exucobot_vr.errors import StateMismatchError
from exucobot_vr.scene.mirror_scene import MirrorScene
from exucobot_vr.scene.room_config import RoomConfig
from exucobot_vr.tracking import RigidTransform, TrackingChain, TrackingConfig


def _swung_pendulum() -> InteractiveModel:
    sim = InteractiveModel.load("pendulum")
    sim.set_wrench([0.0, 40.0, 0.0])
    sim.step(400)
    return sim


def test_applied_state_puts_the_tip_where_the_simulation_has_it() -> None:
    sim = _swung_pendulum()
    scene = MirrorScene("pendulum")
    scene.apply(sim.system_state())
    assert np.allclose(scene.uip_position_mbs_m(), sim.uip_state().position_m, atol=1e-9)
    assert scene.sim_time_s == pytest.approx(sim.sim_time_s)
    assert np.linalg.norm(sim.uip_state().position_m - [0, 0, -0.5]) > 0.1  # it did swing


def test_state_of_another_model_is_refused_naming_sizes_and_models() -> None:
    other = InteractiveModel.load("mass_spring_damper")
    other.step(10)
    scene = MirrorScene("pendulum")
    with pytest.raises(StateMismatchError, match=r"ode2 \d+ received vs 7 local") as info:
        scene.apply(other.system_state())
    assert "model 'pendulum'" in str(info.value) and "same model file" in str(info.value)
    assert scene.applied_states == 0


def test_room_hand_and_knob_start_hidden_and_are_placed_in_the_mbs_frame() -> None:
    scene = MirrorScene("pendulum", room=RoomConfig())
    assert scene.object_pose("room") is None and scene.object_pose("hand") is None
    chain = TrackingChain(TrackingConfig(), scene.rotation_base_mbs)
    sim = _swung_pendulum()
    scene.apply(sim.system_state())
    ee_base = np.array([0.4, 0.0, 0.1])
    T_mbs_vr = chain.mbs_placement(ee_base, scene.uip_position_mbs_m()).inverse()
    scene.place_room(T_mbs_vr @ chain.T_vr_room)
    room = scene.object_pose("room")
    assert room is not None
    # the VR floor point under the robot base: room z = 0 -> VR y = correction (-0.25)
    base_vr = chain.T_vr_robotbase.translation_m
    floor_vr = np.array([base_vr[0], -0.25, base_vr[2]])
    floor_room = chain.T_vr_room.inverse().apply(floor_vr)
    assert floor_room[2] == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(room.apply(floor_room), T_mbs_vr.apply(floor_vr))
    # the EE knob lands on the mirrored UIP
    scene.place_knob(T_mbs_vr.apply(chain.ee_position_vr_m(ee_base)))
    knob = scene.object_pose("knob")
    assert knob is not None and np.allclose(knob.translation_m, scene.uip_position_mbs_m())
    scene.place_hand(RigidTransform.from_translation([0.1, 0.2, 0.3]))
    hand = scene.object_pose("hand")
    assert hand is not None and np.allclose(hand.translation_m, [0.1, 0.2, 0.3])
    scene.place_hand(None)
    assert scene.object_pose("hand") is None


def test_a_50_link_chain_mirrors_too() -> None:
    sim = InteractiveModel.load("chain")
    sim.set_wrench([0.0, 2.0, 0.0])
    sim.step(100)
    scene = MirrorScene("chain")
    assert scene.local_sizes == (150, 150, 0, 50, 0)
    scene.apply(sim.system_state())
    assert np.allclose(scene.uip_position_mbs_m(), sim.uip_state().position_m, atol=1e-9)
