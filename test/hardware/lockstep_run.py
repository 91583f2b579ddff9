"""The real control loop on the fr3 backend against franky-sim in lockstep, on robot time.

`LockstepLoop` wraps `ControlLoop(LoopConfig(backend="fr3", realtime=False))` around the started
backend of `harness.fr3_lockstep.fr3_lockstep`, ticked once per robot millisecond by the test;
`play` streams a scripted reference into the loop's ring when robot time reaches each sample's
due time, ends the motion with a stop request and returns what every tick showed. Nothing here
reads the wall clock: the verdicts cannot depend on the machine's load.

What the simulated end effector does is judged from franky-sim's joint positions (forward
kinematics, Pinocchio) as well as from its reported O_T_EE.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from exucobot_bridge.effort.inertia_compensation import InertiaCompensationConfig
from exucobot_bridge.harness.fr3_lockstep import Fr3Lockstep
from exucobot_bridge.kinematics.panda_kinematics import PandaKinematics
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels, regions
from exucobot_bridge.robot.backend import CONTROL_PERIOD_NS
from exucobot_bridge.robot.franka_config import FrankaConfig
from exucobot_bridge.trajectory.limit_profiles import FR3
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerConfig

Array = NDArray[np.float64]

# franky-sim's EE frame is the Franka Hand TCP: F_T_EE = 103.4 mm along the flange z axis (it
# reports it in F_T_EE). The FR3 has the Panda's kinematic parameters.
FRANKY_SIM_FLANGE_TO_EE_M = 0.1034
SAMPLE_PERIOD_TICKS = 5  # 200 Hz references, as mbs_sim sends them
COUNTERS = ("clamps", "rejected", "skipped", "underruns", "late", "errors", "missed_ticks")
"""The loop's counters a run reports, by their names in loop_layout.STATE_DTYPE."""


def loop_config(**overrides: object) -> LoopConfig:
    """The bridge's loop on franky-sim: fr3 backend, robot time, the streamer's defaults except

    * drift_policy 'measured', gain 8/s: franky-sim turns a Cartesian velocity into joint
      torques with a velocity-only (D) controller, so it loses position (about 2 % of the
      commanded travel), where a Franka integrates the commanded velocity into a desired pose
      it tracks; the measured policy corrects the playout toward the measured position (at
      most max_drift_correction_m_s), so the end effector meets the reference and the tests
      judge the bridge, not franky-sim (8/s: the gain the real-process tests give the bridge
      on franky-sim; with the default 2/s the last millimetres of a correction take seconds);
    * no inertia compensation: franky-sim's O_F_ext_hat_K holds no knob mass to remove.
    """
    streamer = StreamerConfig(drift_policy="measured", drift_gain_per_s=8.0)
    base = LoopConfig(backend="fr3", realtime=False, streamer=streamer,
                      franka=FrankaConfig(realtime_config="ignore"),
                      inertia_compensation=InertiaCompensationConfig(mass_matrix_kg=(0.0,) * 9))
    return replace(base, **overrides)  # type: ignore[arg-type]


class Fk:
    """EE position (3,) of franky-sim's joint positions q (7,), m (the Hand TCP)."""

    def __init__(self) -> None:
        self.kin = PandaKinematics(ee_offset_m=FRANKY_SIM_FLANGE_TO_EE_M, limits=FR3)

    def __call__(self, q: np.ndarray) -> Array:
        self.kin.update(np.asarray(q, dtype=float))
        return np.array(self.kin.ee_pose()[0], dtype=float)


@dataclass
class Trace:
    """Per tick (robot time since the loop started): t_s (n,), s; measured_base_m (n, 3): the
    robot's O_T_EE position, m; fk_base_m (n, 3): FK of its joint positions, m; twist_base
    (n, 6): the commanded twist, m/s, rad/s; reference_base_m (n, 3): the streamer's playout,
    m; state (n,): the streamer state's name; mode (n,): the robot mode. sent_s (m,),
    sent_base_m (m, 3): each reference sample's due time and position. counters: the loop's
    counters at the end; last_error: its last error text ('' if none)."""

    t_s: list[float] = field(default_factory=list)
    measured_base_m: list[Array] = field(default_factory=list)
    fk_base_m: list[Array] = field(default_factory=list)
    twist_base: list[Array] = field(default_factory=list)
    reference_base_m: list[Array] = field(default_factory=list)
    state: list[str] = field(default_factory=list)
    mode: list[str] = field(default_factory=list)
    sent_s: list[float] = field(default_factory=list)
    sent_base_m: list[Array] = field(default_factory=list)
    counters: dict[str, int] = field(default_factory=dict)
    last_error: str = ""

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: np.array(getattr(self, name)) for name in
                ("t_s", "measured_base_m", "fk_base_m", "twist_base", "reference_base_m",
                 "state", "mode", "sent_s", "sent_base_m")}


class LockstepLoop:
    """The real `ControlLoop` on a lockstep fr3 backend; `tick()` advances one robot ms."""

    def __init__(self, run: Fr3Lockstep, config: LoopConfig | None = None) -> None:
        self.channels = LoopChannels(memoryview(bytearray(regions().total)))
        self.loop = ControlLoop(config or loop_config(), run.backend, self.channels,
                                wall_ns=run.clock, monotonic_ns=run.clock, sleep=run.clock.sleep)
        self.t0_ns = self.loop.state.time_ns
        self.fk = Fk()
        self.trace = Trace()
        self._record = np.zeros(L.STATE_WORDS)

    @property
    def now_ns(self) -> int:
        """Robot time since the loop started, ns."""
        return self.loop.state.time_ns - self.t0_ns

    @property
    def start_base_m(self) -> Array:
        return np.array(self.loop.state.position_base_m, dtype=float)

    def tick(self) -> None:
        self.loop.tick()
        record = self._record
        self.channels.state.read_into(record)
        ints = record.view(np.int64)
        tr, state = self.trace, self.loop.state
        tr.t_s.append(self.now_ns * 1e-9)
        tr.measured_base_m.append(np.array(state.position_base_m, dtype=float))
        tr.fk_base_m.append(self.fk(state.q_rad))
        tr.twist_base.append(record[L.S_TWIST:L.S_TWIST + 6].copy())
        tr.reference_base_m.append(record[L.S_REF_POS:L.S_REF_POS + 3].copy())
        tr.state.append(L.STATE_NAMES[int(ints[L.S_STATE])])
        tr.mode.append(state.robot_mode)
        final = L.state_fields(record)
        tr.counters = {name: int(final[name]) for name in COUNTERS}
        tr.last_error = self.channels.read_text()["last_error"]

    def push(self, sample: ReferenceSample, due_s: float) -> None:
        self.channels.ring.push(sample)
        self.trace.sent_s.append(due_s)
        self.trace.sent_base_m.append(np.array(sample.position_base_m, dtype=float))

    def request_stop(self) -> None:
        command = np.zeros(L.COMMAND_WORDS)
        self.channels.command.read_into(command)
        command[L.C_STOP] += 1
        self.channels.command.write(command)

    def finish(self, max_ticks: int = 2000) -> None:
        """Request a stop and tick until the loop ended the motion (motion_finished)."""
        self.request_stop()
        for _ in range(max_ticks):
            if self.loop.finished:
                return
            self.tick()
        raise AssertionError(f"the loop did not end the motion within {max_ticks} ticks "
                             f"after a stop request (streamer {self.trace.state[-1]})")


def play(run: LockstepLoop, offset: Callable[[float], Array | None], after_s: float,
         finish: bool = True) -> Trace:
    """Stream start + offset(t) at 200 Hz on robot time — sample k (sim time (k + 1) × 5 ms,
    velocity by central difference, as the ROS stream sends it) is pushed when robot time since
    the loop started reaches k × 5 ms — until offset returns None; tick `after_s` more; then
    (`finish`) stop the motion. Returns the trace."""
    start = run.start_base_m
    k, period_ns = 0, SAMPLE_PERIOD_TICKS * CONTROL_PERIOD_NS
    streaming, end_ns = True, None
    while True:
        now_ns = run.now_ns
        while streaming and now_ns >= k * period_ns:
            t = (k + 1) * period_ns * 1e-9
            here = offset(t)
            if here is None:
                streaming, end_ns = False, now_ns
                break
            before, after = offset(t - 1e-3), offset(t + 1e-3)
            velocity = ((np.asarray(after) - np.asarray(before)) / 2e-3
                        if before is not None and after is not None else np.zeros(3))
            run.push(ReferenceSample.from_arrays(k, t, period_ns * 1e-9, now_ns, start + here,
                                                 velocity), now_ns * 1e-9)
            k += 1
        if end_ns is not None and now_ns - end_ns >= after_s * 1e9:
            break
        run.tick()
    if finish:
        run.finish()
    return run.trace


def smooth_steps(steps_m: list[Array], move_s: float, hold_s: float
                 ) -> Callable[[float], Array | None]:
    """offset(t): from rest through each step in turn (1 − cos blend over move_s, zero velocity
    at both ends), holding hold_s after each; None after the last hold."""
    def offset(t: float) -> Array | None:
        here = np.zeros(3)
        for step in steps_m:
            if t < move_s:
                return np.asarray(here + step * 0.5 * (1.0 - np.cos(np.pi * t / move_s)))
            here = here + step
            t -= move_s
            if t < hold_s:
                return here
            t -= hold_s
        return None
    return offset


def distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> Array:
    """(N,) distance of each point to the polyline through the (M, 3) vertices, m."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    length2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    out = np.empty(len(points))
    for i, p in enumerate(points):
        u = np.clip(np.einsum("ij,ij->i", p - a, ab) / length2, 0.0, 1.0)
        out[i] = np.min(np.linalg.norm(a + u[:, None] * ab - p, axis=1))
    return out
