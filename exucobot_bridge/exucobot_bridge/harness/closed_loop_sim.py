"""Deterministic, ROS-free lockstep simulation of the whole haptic loop at 1 ms.

One call of :func:`simulate` plays, tick by tick on the robot's 1 ms clock, what the ROS system
does with three processes:

* **mbs_sim**: every 1/``sample_rate_hz`` the filtered user force (EffortFilter output, base →
  MBS) is applied at the UIP, the model is advanced to the tick's time and its UIP motion is sent
  as a ReferenceSample; it arrives in the bridge's ring ``sample_delay_ms`` later.
* **franka_bridge**: the real :class:`~exucobot_bridge.loop.control_loop.ControlLoop` with the
  real :class:`~exucobot_bridge.robot.mock_panda.MockPanda`, ticked once per ms (its clocks are
  the robot clock, so nothing depends on the wall time). Every 1/``wrench_rate_hz`` the wrench is
  read from the loop's state slot, as the node publishes it, and reaches the effort filter
  ``wrench_delay_ms`` later.
* the **user**: ``LoopConfig.scripted_push`` — the mock feels the push, the robot reports
  −push + offsets + noise + m·a of its unmodelled EE mass.

The model starts (and the EE with it) once the effort filter is calibrated from the untouched
robot. Same config, same series: the mock's noise is seeded and nothing reads a clock.

Why the loop can oscillate (measured with this harness, see ``docs/stability.md``): the wrench
the robot reports contains m·a of every mass it does not model, at the EE acceleration — which
is the model's own UIP acceleration, delayed by buffer, transport and robot lag (τ). Fed back
into a model of mass M this gives, at the UIP,

    M ẍ(t) + m ẍ(t − τ) + c ẋ + k x = F_user,

a *neutral* delay equation. Its high-frequency roots obey 1 + (m/M) e^{−sτ} = 0, i.e.
Re s = ln(m/M)/τ: the loop is unstable for m > M (without filtering), however small τ is; with
the streamer's interpolation and the robot's lag in the path the threshold moves somewhat above
M. The velocity/acceleration limits of the robot then bound the growth: an undamped limit cycle.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from exucobot_bridge.effort import EffortFilter, EffortFilterConfig
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.frames.mbs_base_mapping import MbsBaseMapping
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig, ScriptedPush
from exucobot_bridge.loop.loop_layout import LoopChannels, regions
from exucobot_bridge.model import InteractiveModel, ModelConfig
from exucobot_bridge.robot.backend import CONTROL_PERIOD_NS
from exucobot_bridge.robot.mock_panda import MockPanda
from exucobot_bridge.trajectory.reference_sample import ReferenceSample

Array = NDArray[np.float64]


def _default_loop() -> LoopConfig:
    return LoopConfig(realtime=False)


@dataclass(frozen=True)
class ClosedLoopConfig:
    """One closed-loop run (validated on construction; ConfigError names the field).

    duration_s: robot time simulated, s. sample_rate_hz: mbs_sim's reference rate, Hz (<= 1000).
    wrench_rate_hz: rate at which the bridge publishes the wrench, Hz (<= 1000).
    sample_delay_ms, wrench_delay_ms: transport delay mbs_sim → bridge and bridge → mbs_sim,
    whole ms (>= 0). push: the user's push (base frame, robot time since the loop started);
    None = untouched. model, model_params, model_config: the Exudyn model and its settings.
    loop: the bridge's loop config (`realtime` and `scripted_push` are overridden here).
    effort: mbs_sim's effort filter (the default calibrates for 1 s at 30 Hz, like haptic.yaml).
    """

    duration_s: float = 8.0
    sample_rate_hz: float = 100.0
    wrench_rate_hz: float = 30.0
    sample_delay_ms: int = 1
    wrench_delay_ms: int = 1
    push: ScriptedPush | None = field(
        default_factory=lambda: ScriptedPush((5.0, 0.0, 0.0), 0.5, 0.3))
    model: str = "pendulum"
    model_params: Mapping[str, float] = field(default_factory=dict)
    model_config: ModelConfig = field(default_factory=ModelConfig)
    loop: LoopConfig = field(default_factory=_default_loop)
    effort: EffortFilterConfig = field(
        default_factory=lambda: EffortFilterConfig(calibration_samples=30))

    def __post_init__(self) -> None:
        if not 0.0 < self.duration_s <= 600.0:
            raise ConfigError(f"duration_s={self.duration_s!r} must be in (0, 600] s")
        for name in ("sample_rate_hz", "wrench_rate_hz"):
            value = getattr(self, name)
            if not 0.0 < value <= 1000.0:
                raise ConfigError(f"{name}={value!r} must be in (0, 1000] Hz")
        for name in ("sample_delay_ms", "wrench_delay_ms"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value <= 1000:
                raise ConfigError(f"{name}={value!r} must be a whole number of ms in [0, 1000]")
        if self.loop.backend != "mock":
            raise ConfigError(f"loop.backend={self.loop.backend!r}: the simulation runs only "
                              "the mock backend")


@dataclass(frozen=True)
class ClosedLoopResult:
    """Series of one run, one row per 1 ms tick (robot time), base frame.

    t_s (n,): robot time since the loop started, s. reference_base_m (n, 3): the streamer's
    reference position (the model's UIP after buffer and interpolation), m. uip_base_m (n, 3):
    the model's UIP as last sent by mbs_sim, m. measured_base_m (n, 3): the measured EE position,
    m. applied_force_base_n (n, 3): the force the model applies at the UIP, N.
    published_wrench_base (n, 6): the wrench in the loop's state slot (what the node publishes),
    N, N·m. model_start_s: when the model started (calibration done), s; NaN if it never did.
    errors: robot errors during the run; last_error: the last one's text ('' if none).
    """

    t_s: Array
    reference_base_m: Array
    uip_base_m: Array
    measured_base_m: Array
    applied_force_base_n: Array
    published_wrench_base: Array
    model_start_s: float
    errors: int
    last_error: str

    def displacement_m(self) -> Array:
        """Measured EE position minus its value at t = 0, (n, 3), m."""
        return np.asarray(self.measured_base_m - self.measured_base_m[0], dtype=np.float64)


class _Clock:
    """The loop's wall and monotonic clock in lockstep: the robot time, ns."""

    def __init__(self) -> None:
        self.now_ns = 0

    def __call__(self) -> int:
        return self.now_ns


def simulate(config: ClosedLoopConfig) -> ClosedLoopResult:
    """Run the closed loop for `config.duration_s`; see the module docstring."""
    loop_config = replace(config.loop, realtime=False, scripted_push=config.push)
    clock = _Clock()
    channels = LoopChannels(memoryview(bytearray(regions().total)))
    loop = ControlLoop(loop_config, MockPanda(loop_config.mock), channels,
                       wall_ns=clock, monotonic_ns=clock, sleep=lambda _s: None)
    model = InteractiveModel.load(config.model, dict(config.model_params), config.model_config)
    effort = EffortFilter(config.effort)
    rotation = model.rotation_base_from_mbs
    t0_ns = loop.state.time_ns

    n = round(config.duration_s * 1000.0)
    t_s = np.arange(n) * 1e-3
    reference, uip_series, measured = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    force_series, published = np.zeros((n, 3)), np.zeros((n, 6))
    record = np.zeros(L.STATE_WORDS)
    sample_period_ns = round(1e9 / config.sample_rate_hz)
    wrench_period_ns = round(1e9 / config.wrench_rate_hz)
    next_sample_ns, next_wrench_ns = 0, 0
    samples: deque[tuple[int, ReferenceSample]] = deque()
    wrenches: deque[tuple[int, Array]] = deque()
    mapping: MbsBaseMapping | None = None
    model_start_ns: int | None = None
    uip_base = loop.state.position_base_m.copy()
    sequence, last_sim_s = 0, 0.0

    for k in range(n):
        now_ns = k * CONTROL_PERIOD_NS  # since the loop started
        clock.now_ns = t0_ns + now_ns
        while samples and samples[0][0] <= now_ns:
            channels.ring.push(samples.popleft()[1])
        while wrenches and wrenches[0][0] <= now_ns:
            _, wrench = wrenches.popleft()
            effort.update(wrench[:3], wrench[3:], now_ns)
        if now_ns >= next_sample_ns:  # mbs_sim's sample timer
            next_sample_ns += sample_period_ns
            done, needed = effort.calibration_progress
            if mapping is None and done >= needed:
                mapping = MbsBaseMapping.from_start_pose(
                    loop.state.position_base_m, model.uip_state().position_m, rotation)
                model_start_ns = now_ns
            if mapping is not None and model_start_ns is not None:
                force_base = effort.output(now_ns).force_base_n
                model.set_wrench(mapping.vector_to_mbs(force_base))
                model.advance_to((now_ns - model_start_ns) * 1e-9)
                uip = model.uip_state()
                if uip.sim_time_s > last_sim_s:
                    motion = mapping.motion_to_base(uip.position_m, uip.velocity_m_s,
                                                    uip.acceleration_m_s2)
                    sequence += 1
                    samples.append((now_ns + config.sample_delay_ms * CONTROL_PERIOD_NS,
                                    ReferenceSample.from_arrays(
                                        sequence, uip.sim_time_s, uip.sim_time_s - last_sim_s,
                                        now_ns, motion.position_base_m,
                                        motion.velocity_base_m_s,
                                        motion.acceleration_base_m_s2)))
                    last_sim_s = uip.sim_time_s
                    uip_base = motion.position_base_m
        loop.tick()
        channels.state.read_into(record)
        if now_ns >= next_wrench_ns:  # the node's wrench timer
            next_wrench_ns += wrench_period_ns
            wrenches.append((now_ns + config.wrench_delay_ms * CONTROL_PERIOD_NS,
                             record[L.S_WRENCH:L.S_WRENCH + 6].copy()))
        reference[k] = record[L.S_REF_POS:L.S_REF_POS + 3]
        measured[k] = record[L.S_POS:L.S_POS + 3]
        published[k] = record[L.S_WRENCH:L.S_WRENCH + 6]
        uip_series[k] = uip_base
        force_series[k] = rotation @ model.applied_force_mbs_n
    model.close()
    errors = int(record[L.S_ERRORS:L.S_ERRORS + 1].view(np.int64)[0])
    return ClosedLoopResult(
        np.asarray(t_s, dtype=np.float64), reference, uip_series, measured, force_series, published,
        float("nan") if model_start_ns is None else model_start_ns * 1e-9,
        errors, channels.read_text()["last_error"])


def swing_peaks(t_s: Array, x: Array, after_s: float) -> tuple[Array, Array]:
    """Times (s) and values of the positive local maxima of the 1-D signal `x` after `after_s`
    (x should be a swing about zero). Peaks closer than 0.25 s to a bigger one are dropped."""
    sel = t_s > after_s
    t, v = t_s[sel], x[sel]
    inner = (v[1:-1] > v[:-2]) & (v[1:-1] >= v[2:]) & (v[1:-1] > 0.0)
    idx = np.flatnonzero(inner) + 1
    kept: list[int] = []
    for i in idx:
        if kept and t[i] - t[kept[-1]] < 0.25:
            if v[i] > v[kept[-1]]:
                kept[-1] = int(i)
            continue
        kept.append(int(i))
    return t[kept], v[kept]


def log_decrement(t_s: Array, x: Array, after_s: float) -> float:
    """Mean ln(A_i / A_{i+1}) of successive positive peaks of `x` after `after_s`; negative
    when the swing grows. NaN with fewer than two peaks."""
    _, peaks = swing_peaks(t_s, x, after_s)
    if len(peaks) < 2:
        return float("nan")
    return float(np.mean(np.log(peaks[:-1] / peaks[1:])))
