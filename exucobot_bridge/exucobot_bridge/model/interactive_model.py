"""InteractiveModel: the one wrapper around an Exudyn model driven by the user's force.

It loads a user model module (see :mod:`exucobot_bridge.model.model_build`), creates the
``SystemContainer`` and ``mbs``, calls ``build``, and adds what the interaction needs:

* a ``LoadForceVector`` at the UIP marker whose value is the latest user force
  (:meth:`InteractiveModel.set_wrench`, MBS frame, N; locked axes zeroed);
* the pre-step hook (``ModelBuild.pre_step`` and :meth:`add_pre_step_hook`) as Exudyn's
  PreStepUserFunction, installed only when a hook exists (it costs a Python call per step);
* UIP readout: position, velocity and acceleration are read from the marker's body or node
  output on demand (no Exudyn sensors: they would store data every step for nothing);
* step-wise generalised-α integration (fixed step, spectral radius from
  :class:`~exucobot_bridge.model.model_config.ModelConfig`) through
  ``MainSolverImplicitSecondOrder.SolveSteps``, initialised on the first step;
* system state export / import for the VR mirror.

A model is either *integrating* (it has stepped) or a *mirror* (a state was applied to it);
the two roles exclude each other. Node code uses only this class, never ``mbs.systemData``.
Nothing here reads a clock; real-time pacing is :class:`~exucobot_bridge.model.RealtimePacer`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from types import ModuleType
from typing import Any

import exudyn as exu
import numpy as np
from exudyn.itemInterface import LoadForceVector, ObjectGround, VObjectGround
from numpy.typing import ArrayLike, NDArray

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.model.errors import (
    ModelBuildError,
    ModelStateError,
    SolverError,
    WrenchError,
)
from exucobot_bridge.model.model_build import ModelBuild, PreStepHook
from exucobot_bridge.model.model_config import ModelConfig
from exucobot_bridge.model.model_loader import load_model_module
from exucobot_bridge.model.model_state import SystemStateArrays, UipState

_Motion = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
_BODY_MARKERS = ("BodyRigid", "BodyPosition")
_NODE_MARKERS = ("NodeRigid", "NodePosition")
_OUTPUT = exu.OutputVariableType
_CURRENT = exu.ConfigurationType.Current
_VISUALIZATION = exu.ConfigurationType.Visualization


class InteractiveModel:
    """An assembled Exudyn model with a user force at its UIP and a step-wise solver.

    Args:
        module: the imported model module (has ``build(mbs, params) -> ModelBuild``).
        params: model parameters passed to ``build`` unchanged (the model validates them).
        config: framework settings (step size, spectral radius, locked axes, Newton).
        model_name: name used in error messages; defaults to the module's name.

    Raises:
        ConfigError: a model parameter is invalid (raised by the model, passed through).
        ModelBuildError: naming the model if ``build`` raises, returns something else than a
            ModelBuild, gives an invalid or unsupported UIP marker, or assembly fails.
    """

    def __init__(
        self,
        module: ModuleType,
        params: Mapping[str, Any] | None = None,
        config: ModelConfig | None = None,
        *,
        model_name: str | None = None,
    ) -> None:
        self._name = model_name or module.__name__
        self._config = config or ModelConfig()
        self._params: Mapping[str, Any] = dict(params or {})
        self._system_container = exu.SystemContainer()
        self._mbs = self._system_container.AddSystem()
        self._build = self._call_build(module)
        self._uip_reader = self._make_uip_reader(self._build.uip_marker)
        if self._build.graphics:
            self._mbs.AddObject(
                ObjectGround(visualization=VObjectGround(graphicsData=list(self._build.graphics)))
            )
        self._force_load = self._mbs.AddLoad(
            LoadForceVector(markerNumber=self._build.uip_marker, loadVector=[0.0, 0.0, 0.0])
        )
        self._force_mask = np.array(self._config.force_mask)
        self._applied_force_mbs_n = np.zeros(3)
        self._hooks: list[PreStepHook] = []
        if self._build.pre_step is not None:
            self._hooks.append(self._build.pre_step)
        try:
            self._mbs.Assemble()
        except Exception as exc:
            raise ModelBuildError(
                f"model '{self._name}': mbs.Assemble() failed: {type(exc).__name__}: {exc}"
            ) from exc
        self._settings = self._make_settings()
        self._solver: Any = None
        self._step_index = 0
        self._start_time_s = 0.0
        self._mirror = False
        self._mirror_time_s = 0.0

    @classmethod
    def load(
        cls,
        model: str,
        params: Mapping[str, Any] | None = None,
        config: ModelConfig | None = None,
    ) -> InteractiveModel:
        """Load by bundled name (``"pendulum"``), dotted module name or ``.py`` path and build.

        Raises:
            ModelLoadError: the module is not found, fails to import or has no ``build``.
            ModelBuildError: see the class docstring.
        """
        return cls(load_model_module(model), params, config, model_name=model)

    # ---------------------------------------------------------------- properties
    @property
    def name(self) -> str:
        return self._name

    @property
    def build_info(self) -> ModelBuild:
        """What the model's build returned (UIP marker, rotation, graphics, ...)."""
        return self._build

    @property
    def config(self) -> ModelConfig:
        return self._config

    @property
    def rotation_base_from_mbs(self) -> NDArray[np.float64]:
        """Model's MBS -> robot base rotation, 3x3 (identity if the model gives none)."""
        return self._build.rotation_matrix()

    @property
    def step_size_s(self) -> float:
        return self._config.step_size_s

    @property
    def sim_time_s(self) -> float:
        """Current simulation time, s (an integer number of steps since start)."""
        if self._mirror:
            return self._mirror_time_s
        return self._start_time_s + self._step_index * self._config.step_size_s

    @property
    def steps_taken(self) -> int:
        return self._step_index

    @property
    def is_mirror(self) -> bool:
        """True once a system state was applied; a mirror cannot step."""
        return self._mirror

    @property
    def applied_force_mbs_n(self) -> NDArray[np.float64]:
        """Force currently applied at the UIP after axis locking, MBS frame, N."""
        return self._applied_force_mbs_n.copy()

    @property
    def system_container(self) -> Any:
        """The Exudyn SystemContainer, for attaching a renderer (VR mirror) only."""
        return self._system_container

    # ---------------------------------------------------------------- interaction
    def set_wrench(self, force_mbs_n: ArrayLike) -> None:
        """Set the user's force at the UIP (MBS frame, N, shape (3,)); it acts from the next
        step on and stays until set again. Components along locked axes are zeroed.

        Raises:
            WrenchError: wrong shape or a non-finite component (nothing is applied).
        """
        force = np.asarray(force_mbs_n, dtype=float)
        if force.shape != (3,):
            raise WrenchError(
                f"model '{self._name}': force must have shape (3,), got {force.shape}"
            )
        if not np.all(np.isfinite(force)):
            raise WrenchError(f"model '{self._name}': non-finite force {force.tolist()}")
        masked = force * self._force_mask
        if not np.array_equal(masked, self._applied_force_mbs_n):
            self._mbs.SetLoadParameter(self._force_load, "loadVector", masked.tolist())
            self._applied_force_mbs_n = masked

    def add_pre_step_hook(self, hook: PreStepHook) -> None:
        """Call ``hook(t_s)`` before every integration step, ``t_s`` being the time that step
        will reach; register hooks before the first step."""
        if self._solver is not None:
            raise ModelStateError(f"model '{self._name}': add pre-step hooks before the first step")
        self._hooks.append(hook)

    def uip_state(self) -> UipState:
        """UIP position, velocity and acceleration in the MBS frame at :attr:`sim_time_s`."""
        position, velocity, acceleration = self._uip_reader()
        if self._mirror:
            acceleration = np.zeros(3)
        return UipState(position, velocity, acceleration, self.sim_time_s)

    # ---------------------------------------------------------------- stepping
    def step(self, n_steps: int = 1) -> None:
        """Integrate ``n_steps`` fixed steps of :attr:`step_size_s`.

        Raises:
            ModelStateError: the model is a mirror, or n_steps < 0.
            SolverError: Exudyn's Newton iteration failed (the state is then undefined).
        """
        if self._mirror:
            raise ModelStateError(
                f"model '{self._name}' is a mirror (a system state was applied); it cannot step"
            )
        if n_steps < 0:
            raise ModelStateError(f"model '{self._name}': n_steps must be >= 0, got {n_steps}")
        if n_steps == 0:
            return
        solver = self._ensure_solver()
        start_s = self.sim_time_s
        solver.it.startTime = start_s
        solver.it.endTime = start_s + n_steps * self._config.step_size_s
        solver.it.numberOfSteps = n_steps
        try:
            ok = solver.SolveSteps(self._mbs, self._settings)
        except Exception as exc:
            raise SolverError(
                f"model '{self._name}': integration failed at t = {start_s:.3f} s: "
                f"{type(exc).__name__}: {exc}"
            ) from exc
        if not ok:
            raise SolverError(
                f"model '{self._name}': integration failed at t = {start_s:.3f} s: "
                f"{solver.GetErrorString()}"
            )
        self._step_index += n_steps

    def advance_to(self, sim_time_s: float) -> int:
        """Step until the simulation time is the last step point <= ``sim_time_s``.

        Returns the number of steps taken (0 if already there or past it).
        """
        if not math.isfinite(sim_time_s):
            raise ModelStateError(f"model '{self._name}': target time {sim_time_s} is not finite")
        n_steps = math.floor((sim_time_s - self.sim_time_s) / self._config.step_size_s + 1e-9)
        if n_steps > 0:
            self.step(n_steps)
            return n_steps
        return 0

    def close(self) -> None:
        """Finalize the Exudyn solver (idempotent)."""
        if self._solver is not None:
            self._solver.FinalizeSolver(self._mbs, self._settings)
            self._solver = None

    # ---------------------------------------------------------------- mirror
    def system_state(self) -> SystemStateArrays:
        """Copy of the current system coordinates (for the VR mirror message)."""
        ode2, ode2_t, ode1, algebraic, data = self._mbs.systemData.GetSystemState(_CURRENT)
        return SystemStateArrays.from_arrays(ode2, ode2_t, ode1, algebraic, data, self.sim_time_s)

    def apply_system_state(self, state: SystemStateArrays) -> None:
        """Set ``state`` (from an identically built model) as the current and visualisation state
        and redraw. Turns this model into a mirror: it can no longer step.

        Raises:
            ModelStateError: this model has already integrated, or the state's sizes do not match
                this system (built from a different model or with other parameters).
        """
        if self._solver is not None or self._step_index > 0:
            raise ModelStateError(
                f"model '{self._name}' has integrated; apply_system_state is for a "
                "non-integrating mirror"
            )
        expected = self._state_sizes()
        if state.sizes() != expected:
            raise ModelStateError(
                f"model '{self._name}': state sizes (ode2, ode2_t, ode1, algebraic, data) "
                f"{state.sizes()} do not match this system {expected}; build the mirror from the "
                "same model module and parameters"
            )
        state_list = [state.ode2, state.ode2_t, state.ode1, state.algebraic, state.data]
        system_data = self._mbs.systemData
        for configuration in (_CURRENT, _VISUALIZATION):
            # the stub asks for lists; numpy arrays work
            system_data.SetSystemState(state_list, configuration)  # type: ignore[arg-type]
            system_data.SetTime(state.sim_time_s, configuration)
        self._mirror = True
        self._mirror_time_s = state.sim_time_s
        self._mbs.SendRedrawSignal()

    # ---------------------------------------------------------------- internals
    def _call_build(self, module: ModuleType) -> ModelBuild:
        try:
            result = module.build(self._mbs, self._params)
        except ConfigError:
            raise  # a model parameter is invalid; the message names the model and parameter
        except Exception as exc:
            raise ModelBuildError(
                f"model '{self._name}': build(mbs, params) raised {type(exc).__name__}: {exc}"
            ) from exc
        if not isinstance(result, ModelBuild):
            raise ModelBuildError(
                f"model '{self._name}': build(mbs, params) must return a ModelBuild, "
                f"got {type(result).__name__}"
            )
        return result

    def _make_uip_reader(self, marker: int) -> Callable[[], _Motion]:
        n_markers = self._mbs.systemData.NumberOfMarkers()
        if not 0 <= marker < n_markers:
            raise ModelBuildError(
                f"model '{self._name}': uip_marker {marker} does not exist "
                f"(the system has {n_markers} markers)"
            )
        info = self._mbs.GetMarker(marker)
        marker_type = info["markerType"]
        mbs = self._mbs
        if marker_type in _BODY_MARKERS:
            body = info["bodyNumber"]
            local = list(np.asarray(info["localPosition"], dtype=float))

            def read_body() -> _Motion:
                position, velocity, acceleration = (
                    np.asarray(mbs.GetObjectOutputBody(body, variable, local), dtype=float)
                    for variable in (_OUTPUT.Position, _OUTPUT.Velocity, _OUTPUT.Acceleration)
                )
                return position, velocity, acceleration

            return read_body
        if marker_type in _NODE_MARKERS:
            node = info["nodeNumber"]

            def read_node() -> _Motion:
                position, velocity, acceleration = (
                    np.asarray(mbs.GetNodeOutput(node, variable), dtype=float)
                    for variable in (_OUTPUT.Position, _OUTPUT.Velocity, _OUTPUT.Acceleration)
                )
                return position, velocity, acceleration

            return read_node
        supported = ", ".join(f"Marker{kind}" for kind in _BODY_MARKERS + _NODE_MARKERS)
        raise ModelBuildError(
            f"model '{self._name}': uip_marker {marker} is a Marker{marker_type}; "
            f"choose one of: {supported}"
        )

    def _make_settings(self) -> Any:
        settings = exu.SimulationSettings()
        integration = settings.timeIntegration
        integration.numberOfSteps = 1
        integration.endTime = self._config.step_size_s
        integration.verboseMode = 0
        integration.generalizedAlpha.spectralRadius = self._config.spectral_radius
        integration.newton.useModifiedNewton = self._config.modified_newton
        integration.newton.relativeTolerance = self._config.newton_relative_tolerance
        integration.newton.absoluteTolerance = self._config.newton_absolute_tolerance
        settings.solution.file.write = False
        settings.solution.sensors.active = False
        settings.solution.restart.write = False
        return settings

    def _ensure_solver(self) -> Any:
        if self._solver is None:
            if self._hooks:
                hooks = tuple(self._hooks)

                def pre_step(_mbs: Any, t: float) -> bool:
                    for hook in hooks:
                        hook(t)
                    return True

                self._mbs.SetPreStepUserFunction(pre_step)
            solver = exu.MainSolverImplicitSecondOrder()
            try:
                # the stub lacks the arguments
                solver.InitializeSolver(self._mbs, self._settings)  # type: ignore[call-arg, misc]
            except Exception as exc:
                raise SolverError(
                    f"model '{self._name}': solver initialisation failed: "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
            self._solver = solver
        return self._solver

    def _state_sizes(self) -> tuple[int, int, int, int, int]:
        system_data = self._mbs.systemData
        ode2 = system_data.ODE2Size()
        return (ode2, ode2, system_data.ODE1Size(), system_data.AEsize(), system_data.DataSize())
