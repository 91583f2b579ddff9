"""A scenario of the simulated-time system harness: model, links, clocks, robot, user input.

Validated on construction; a bad value raises ConfigError naming the field ("scenario
seed=1.5 must be an integer"). `Scenario.from_mapping` builds one from plain data (a YAML file
or command-line `name=value` pairs) and refuses unknown names, listing the valid ones.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from exucobot_bridge.effort import EffortFilterConfig
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.harness.transport import IDEAL, THESIS_NETWORK, LinkConfig, StallWindow
from exucobot_bridge.loop.loop_config import LoopConfig, ScriptedPush
from exucobot_bridge.model import ModelConfig, ModelLoadError, load_model_module
from exucobot_bridge.robot.mock_panda import MockPandaConfig
from exucobot_bridge.simulation.sim_session import SimSessionConfig

LINK_NAMES = ("reference", "wrench", "pose", "status", "user_wrench")
"""reference: mbs_sim → bridge (best effort); wrench, pose, status: bridge → mbs_sim;
user_wrench: a replayer → bridge (reliable, in order)."""

NETWORKS = {"ideal": IDEAL, "thesis": THESIS_NETWORK}


def _default_loop() -> LoopConfig:
    return LoopConfig(realtime=False)


@dataclass(frozen=True)
class Links:
    """The transport of every link (see LINK_NAMES)."""

    reference: LinkConfig = IDEAL
    wrench: LinkConfig = IDEAL
    pose: LinkConfig = IDEAL
    status: LinkConfig = IDEAL
    user_wrench: LinkConfig = field(default_factory=lambda: LinkConfig(in_order=True))


@dataclass(frozen=True)
class Scenario:
    """One run of the whole loop in simulated time.

    duration_s: robot time simulated, s. seed: seeds every link (and, unless the mock's own seed
    is set, the mock's noise). model, model_params, model_config: the Exudyn model.
    session: mbs_sim's session (sample and state rate...). wrench_rate_hz, pose_rate_hz,
    status_rate_hz: the bridge's publishing rates, Hz. links: transport per link.
    clock_skew: the simulation PC's clock rate minus the robot's, relative (0.005 = 0.5 %
    fast). sim_stalls: windows of simulation-PC time in which mbs_sim's timer does not fire
    (its executor stalls; it fires once at the end). push: the user's scripted push (robot
    time since the first sample). user_wrench_file: an MCAP recording whose /franka/user_wrench
    is replayed, as effort_replay does, `user_wrench_start_s` after the first sample.
    loop: the bridge's loop (`realtime` and `scripted_push` are set here; a backend other than
    the mock needs a robot rig, `system_sim.run(..., rig=)`).
    effort: mbs_sim's effort filter.
    """

    duration_s: float = 8.0
    seed: int = 0
    model: str = "pendulum"
    model_params: Mapping[str, float] = field(default_factory=dict)
    model_config: ModelConfig = field(default_factory=ModelConfig)
    session: SimSessionConfig = field(default_factory=SimSessionConfig)
    wrench_rate_hz: float = 250.0
    pose_rate_hz: float = 100.0
    status_rate_hz: float = 10.0
    links: Links = field(default_factory=Links)
    clock_skew: float = 0.0
    sim_stalls: tuple[StallWindow, ...] = ()
    push: ScriptedPush | None = field(
        default_factory=lambda: ScriptedPush((5.0, 0.0, 0.0), 1.0, 0.3))
    user_wrench_file: Path | None = None
    user_wrench_start_s: float = 1.0
    loop: LoopConfig = field(default_factory=_default_loop)
    effort: EffortFilterConfig = field(
        default_factory=lambda: EffortFilterConfig(calibration_samples=250))

    def __post_init__(self) -> None:
        if not (isinstance(self.duration_s, int | float) and 0.0 < self.duration_s <= 7200.0):
            raise ConfigError(f"scenario duration_s={self.duration_s!r} must be in (0, 7200] s")
        if not isinstance(self.seed, numbers.Integral) or isinstance(self.seed, bool):
            raise ConfigError(f"scenario seed={self.seed!r} must be an integer")
        try:
            load_model_module(self.model)
        except ModelLoadError as exc:
            raise ConfigError(f"scenario model={self.model!r}: {exc}") from exc
        for name in ("wrench_rate_hz", "pose_rate_hz", "status_rate_hz"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0.0 < value <= 1000.0):
                raise ConfigError(f"scenario {name}={value!r} must be in (0, 1000] Hz")
        if not (isinstance(self.clock_skew, int | float) and abs(self.clock_skew) <= 0.05):
            raise ConfigError(f"scenario clock_skew={self.clock_skew!r} must be in "
                              "[-0.05, 0.05] (relative rate difference)")
        if self.user_wrench_file is not None and not Path(self.user_wrench_file).is_file():
            raise ConfigError(f"scenario user_wrench_file={str(self.user_wrench_file)!r} is not "
                              "a file")
        if not (math.isfinite(self.user_wrench_start_s) and self.user_wrench_start_s >= 0.0):
            raise ConfigError(f"scenario user_wrench_start_s={self.user_wrench_start_s!r} must "
                              "be >= 0 s")

    @staticmethod
    def from_mapping(values: Mapping[str, Any]) -> Scenario:
        """Build from plain data: top-level fields; `links.<name>` as a mapping of LinkConfig
        fields or a network name ('ideal', 'thesis'); `push` as {force_n, start_s,
        duration_s} or null; `session`, `effort`, `mock`, `streamer` as mappings of their
        config fields. Unknown names raise ConfigError listing the valid ones."""
        values = dict(values)
        kwargs: dict[str, Any] = {}
        simple = {"duration_s", "seed", "model", "wrench_rate_hz", "pose_rate_hz",
                  "status_rate_hz", "clock_skew", "user_wrench_start_s"}
        nested = {"links", "push", "session", "effort", "mock", "streamer", "model_params",
                  "sim_stalls", "user_wrench_file", "user_wrench_delay_s"}
        unknown = sorted(set(values) - simple - nested)
        if unknown:
            raise ConfigError(f"unknown scenario field(s) {', '.join(unknown)}; valid: "
                              f"{', '.join(sorted(simple | nested))}")
        for name in simple & set(values):
            kwargs[name] = values[name]
        if "model_params" in values:
            kwargs["model_params"] = {str(k): float(v) for k, v in values["model_params"].items()}
        if "links" in values:
            kwargs["links"] = _links(values["links"])
        if "push" in values:
            push = values["push"]
            kwargs["push"] = None if push is None else ScriptedPush(
                tuple(float(f) for f in _get(push, "force_n", "push")),  # type: ignore[arg-type]
                float(_get(push, "start_s", "push")), float(_get(push, "duration_s", "push")))
        if "session" in values:
            kwargs["session"] = _config(SimSessionConfig, values["session"], "session")
        if "effort" in values:
            kwargs["effort"] = _config(EffortFilterConfig, values["effort"], "effort")
        if "sim_stalls" in values:
            kwargs["sim_stalls"] = tuple(_config(StallWindow, s, "sim_stalls")
                                         for s in values["sim_stalls"])
        if values.get("user_wrench_file"):
            kwargs["user_wrench_file"] = Path(values["user_wrench_file"])
        loop = _default_loop()
        if "mock" in values:
            loop = replace(loop, mock=_config(MockPandaConfig, values["mock"], "mock"))
        if "streamer" in values:
            loop = replace(loop, streamer=_config(type(loop.streamer), values["streamer"],
                                                  "streamer"))
        if "user_wrench_delay_s" in values:
            loop = replace(loop, user_wrench_delay_s=float(values["user_wrench_delay_s"]))
        kwargs["loop"] = loop
        return Scenario(**kwargs)


def _get(mapping: Mapping[str, Any], key: str, what: str) -> Any:
    if not isinstance(mapping, Mapping) or key not in mapping:
        raise ConfigError(f"scenario {what} needs '{key}'")
    return mapping[key]


def _config(cls: type[Any], values: Any, what: str) -> Any:
    if not isinstance(values, Mapping):
        raise ConfigError(f"scenario {what} must be a mapping of its fields, got {values!r}")
    valid = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - valid)
    if unknown:
        raise ConfigError(f"unknown scenario {what} field(s) {', '.join(unknown)}; valid: "
                          f"{', '.join(sorted(valid))}")
    converted = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    try:
        return cls(**converted)
    except ConfigError as exc:
        raise ConfigError(f"scenario {what}: {exc}") from exc


def _link(value: Any, name: str) -> LinkConfig:
    if isinstance(value, str):
        if value not in NETWORKS:
            raise ConfigError(f"scenario links.{name}={value!r}: unknown network; choose one of "
                              f"{', '.join(NETWORKS)} or give LinkConfig fields")
        return NETWORKS[value]
    if isinstance(value, Mapping) and "stalls" in value:
        value = {**value, "stalls": tuple(_config(StallWindow, s, f"links.{name}.stalls")
                                          for s in value["stalls"])}
    link: LinkConfig = _config(LinkConfig, value, f"links.{name}")
    return link


def _links(values: Any) -> Links:
    if not isinstance(values, Mapping):
        raise ConfigError(f"scenario links must be a mapping of {', '.join(LINK_NAMES)}")
    unknown = sorted(set(values) - set(LINK_NAMES))
    if unknown:
        raise ConfigError(f"unknown scenario link(s) {', '.join(unknown)}; valid: "
                          f"{', '.join(LINK_NAMES)}")
    return Links(**{name: _link(v, name) for name, v in values.items()})
