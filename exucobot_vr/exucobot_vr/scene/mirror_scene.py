"""MirrorScene: the one wrapper around the VR side's Exudyn system.

It builds the *same model module* as ``mbs_sim`` (through
:class:`~exucobot_bridge.model.InteractiveModel`, which never integrates here), plus three
ground objects of its own: the room, the hand marker and the end-effector knob. States
received from the simulation are applied unchanged (systemData + time); the mirrored model
therefore lives in its MBS frame, and the scene frame of the renderer *is* the MBS frame.
Room, hand and knob are placed into it through ``T_mbs_vr`` from the tracking chain.

A state whose array sizes do not match the local build is refused
(:class:`~exucobot_vr.errors.StateMismatchError`, naming the differing arrays).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import ModuleType
from typing import Any

import exudyn as exu
import numpy as np
from exudyn.itemInterface import ObjectGround, VObjectGround
from numpy.typing import NDArray

from exucobot_bridge.model import InteractiveModel, SystemStateArrays, load_model_module
from exucobot_bridge.model.model_build import ModelBuild
from exucobot_vr.errors import StateMismatchError
from exucobot_vr.scene.hand_marker import hand_graphics, knob_graphics
from exucobot_vr.scene.room_config import RoomConfig
from exucobot_vr.scene.room_geometry import room_graphics
from exucobot_vr.tracking.rigid_transform import RigidTransform
from exucobot_vr.web.scene_export import GraphicsItem

ARRAY_NAMES = ("ode2", "ode2_t", "ode1", "algebraic", "data")
_BODY_TYPES = ("RigidBody", "MassPoint", "Ground")
"""Object types whose graphics the web viewer shows, moved by the body's pose (a ground: its
reference pose)."""


def _with_scene_objects(module: ModuleType, room: RoomConfig,
                        objects: dict[str, int]) -> ModuleType:
    """A model module whose build is the user's build plus hidden room/hand/knob grounds."""
    wrapper = ModuleType(f"{module.__name__}__vr_mirror")

    def build(mbs: Any, params: Mapping[str, object]) -> ModelBuild:
        result: ModelBuild = module.build(mbs, params)
        for name, data in (("room", room_graphics(room)), ("hand", hand_graphics()),
                           ("knob", knob_graphics())):
            if data:
                ground = ObjectGround(  # type: ignore[no-untyped-call]
                    visualization=VObjectGround(show=False, graphicsData=data))
                objects[name] = int(mbs.AddObject(ground))
        return result

    wrapper.build = build  # type: ignore[attr-defined]
    return wrapper


class MirrorScene:
    """The mirrored model with the room, the hand marker and the end-effector knob.

    Args:
        model: model as ``mbs_sim`` takes it (bundled name, dotted module or ``.py`` path).
        model_params: the model parameters, the same as on the simulation side.
        room: the room to draw.

    Raises:
        ModelLoadError, ModelBuildError, ConfigError: from the model interface, naming the model.
    """

    def __init__(self, model: str, model_params: Mapping[str, Any] | None = None,
                 room: RoomConfig | None = None) -> None:
        self.model_name = model
        self.model_params = dict(model_params or {})
        self._objects: dict[str, int] = {}
        module = _with_scene_objects(load_model_module(model), room or RoomConfig(),
                                     self._objects)
        self._model = InteractiveModel(module, self.model_params, model_name=model)
        initial = self._model.system_state()
        self.local_sizes = initial.sizes()
        self._mbs: Any = self._model.system_container.GetSystem(0)
        self._applied = 0
        self._graphics_indices: list[int] | None = None

    # ------------------------------------------------------------------ the model
    @property
    def system_container(self) -> Any:
        """Exudyn SystemContainer, for the renderer."""
        return self._model.system_container

    @property
    def rotation_base_mbs(self) -> NDArray[np.float64]:
        """R_base_mbs of the model (3, 3)."""
        return self._model.rotation_base_from_mbs

    @property
    def applied_states(self) -> int:
        return self._applied

    @property
    def sim_time_s(self) -> float:
        return self._model.sim_time_s

    def describe(self) -> str:
        params = ", ".join(f"{k}={v}" for k, v in sorted(self.model_params.items()))
        return f"model '{self.model_name}'" + (f" ({params})" if params else "") + \
            f", array sizes {dict(zip(ARRAY_NAMES, self.local_sizes, strict=True))}"

    def check(self, state: SystemStateArrays) -> None:
        """Raise StateMismatchError naming each array whose size differs from the local build."""
        received = state.sizes()
        if received == self.local_sizes:
            return
        differing = [f"{name} {got} received vs {want} local"
                     for name, got, want in zip(ARRAY_NAMES, received, self.local_sizes,
                                                strict=True) if got != want]
        raise StateMismatchError(
            "MbsState does not fit the local model, refusing to apply it: "
            + "; ".join(differing) + f". vr_sync built {self.describe()}; load the same model "
            "file and model_params as mbs_sim")

    def apply(self, state: SystemStateArrays) -> None:
        """Show ``state`` (systemData + time). Raises StateMismatchError (nothing applied)."""
        self.check(state)
        self._model.apply_system_state(state)
        self._applied += 1

    def uip_position_mbs_m(self) -> NDArray[np.float64]:
        """UIP of the shown state, MBS frame, m."""
        return self._model.uip_state().position_m

    # ------------------------------------------------------------------ placement
    def _place(self, name: str, T_mbs_obj: RigidTransform | None) -> None:
        index = self._objects.get(name)
        if index is None:
            return
        if T_mbs_obj is None:
            self._mbs.SetObjectParameter(index, "Vshow", False)
            return
        self._mbs.SetObjectParameter(index, "referencePosition", T_mbs_obj.translation_m.tolist())
        self._mbs.SetObjectParameter(index, "referenceRotation", T_mbs_obj.rotation.tolist())
        self._mbs.SetObjectParameter(index, "Vshow", True)

    def place_room(self, T_mbs_room: RigidTransform | None) -> None:
        """Pose of the room frame in the MBS frame (None hides the room)."""
        self._place("room", T_mbs_room)

    def place_hand(self, T_mbs_hand: RigidTransform | None) -> None:
        self._place("hand", T_mbs_hand)

    def place_knob(self, position_mbs_m: NDArray[np.float64] | None) -> None:
        self._place("knob", None if position_mbs_m is None
                    else RigidTransform.from_translation(position_mbs_m))

    def object_pose(self, name: str) -> RigidTransform | None:
        """Current pose of 'room', 'hand' or 'knob' in the MBS frame; None if hidden."""
        index = self._objects.get(name)
        if index is None:
            return None
        info = self._mbs.GetObject(index)
        if not info["Vshow"]:
            return None
        return RigidTransform(np.asarray(info["referenceRotation"]),
                              np.asarray(info["referencePosition"]))

    # ------------------------------------------------------------------ web export
    def graphics_items(self) -> list[GraphicsItem]:
        """Every ground and body that carries graphics data, in its own frame: the model's
        bodies ('object <index>'), its scenery and the room, hand and knob (by name)."""
        names = {index: name for name, index in self._objects.items()}
        items = []
        for index in self._graphics_objects():
            info = self._mbs.GetObject(index, addGraphicsData=True)
            items.append(GraphicsItem(names.get(index, f"object {index}"),
                                      list(info["VgraphicsData"])))
        return items

    def item_poses(self) -> dict[str, RigidTransform | None]:
        """Each graphics item's pose in the MBS frame for the shown state (None: hidden)."""
        names = {index: name for name, index in self._objects.items()}
        poses: dict[str, RigidTransform | None] = {}
        for index in self._graphics_objects():
            poses[names.get(index, f"object {index}")] = self._object_pose_mbs(index)
        return poses

    def _graphics_objects(self) -> list[int]:
        """Indices of the objects with graphics (found once: the build does not change)."""
        if self._graphics_indices is None:
            indices = []
            for index in range(self._mbs.systemData.NumberOfObjects()):
                info = self._mbs.GetObject(index, addGraphicsData=True)
                if info["objectType"] in _BODY_TYPES and info.get("VgraphicsData"):
                    indices.append(index)
            self._graphics_indices = indices
        return self._graphics_indices

    def _object_pose_mbs(self, index: int) -> RigidTransform | None:
        info = self._mbs.GetObject(index)
        if not info["Vshow"]:
            return None
        if info["objectType"] == "Ground":
            return RigidTransform(np.asarray(info["referenceRotation"]),
                                  np.asarray(info["referencePosition"]))
        current = exu.ConfigurationType.Current
        position = self._mbs.GetObjectOutputBody(index, exu.OutputVariableType.Position,
                                                 localPosition=[0.0, 0.0, 0.0],
                                                 configuration=current)
        if info["objectType"] == "MassPoint":
            return RigidTransform.from_translation(np.asarray(position))
        rotation = self._mbs.GetObjectOutputBody(index, exu.OutputVariableType.RotationMatrix,
                                                 localPosition=[0.0, 0.0, 0.0],
                                                 configuration=current)
        return RigidTransform(np.reshape(rotation, (3, 3)), np.asarray(position))

    def redraw(self) -> None:
        self._mbs.SendRedrawSignal()
