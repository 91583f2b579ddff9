"""The whole haptic loop in simulated time, one process, deterministic.

:func:`run` plays a :class:`~exucobot_bridge.harness.scenario.Scenario` tick by tick on the
robot's 1 ms clock with the real parts of every node:

* **mbs_sim** — the real :class:`~exucobot_bridge.simulation.sim_session.SimSession` around the
  real Exudyn model and effort filter, ticked by its sample timer on the simulation PC's
  clock (the robot's, skewed by `clock_skew`; silent during `sim_stalls`);
* **franka_bridge** — its node's intake (``loop/reference_intake.py``,
  ``loop/user_wrench_intake.py``) and the real
  :class:`~exucobot_bridge.loop.control_loop.ControlLoop`
  (streamer, limit guard, user-wrench playout, inertia compensation) with the real
  :class:`~exucobot_bridge.robot.mock_panda.MockPanda` (noise, offsets, reflexes, joint
  limits), ticked once per ms; the node's publishing (pose, wrench, status) at its rates;
* **the links between them** — a seeded :class:`~exucobot_bridge.harness.transport.Link` each
  (delay, loss, bursts, stalls, reordering);
* **the user** — the mock's scripted push, and/or a recording's wrench replayed as
  effort_replay does (same loading and conversion), stamped with its due time.

Nothing reads a clock: the same scenario gives bit-identical series.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol, cast

import numpy as np
from numpy.typing import NDArray

from exucobot_bridge.effort import EffortFilter
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.harness.callback_lockstep import CallbackLockstep
from exucobot_bridge.harness.scenario import LINK_NAMES, Scenario
from exucobot_bridge.harness.transport import Link, LinkStats, link_rng
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_layout import LoopChannels, regions
from exucobot_bridge.loop.reference_intake import ReferenceIntake
from exucobot_bridge.loop.tick_history import TickBacklog
from exucobot_bridge.loop.user_wrench_intake import UserWrenchIntake
from exucobot_bridge.model import InteractiveModel
from exucobot_bridge.robot.backend import CONTROL_PERIOD_NS, RobotBackend
from exucobot_bridge.robot.mock_panda import MockPanda
from exucobot_bridge.simulation.sim_session import LogEvent, SimSession
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerStats

Array = NDArray[np.float64]
FRAME = "panda_link0"


@dataclass(frozen=True)
class SystemRun:
    """The series of one run; per-tick arrays have one row per 1 ms robot tick, base frame.

    t_s (n,): robot time since the loop started, s. reference_base_m (n, 3): the streamer's
    reference (the model's UIP after transport, buffer and interpolation), m.
    measured_base_m (n, 3): the robot's measured EE position, m. twist_base (n, 6): the
    commanded twist, m/s and rad/s. published_wrench_base (n, 6): what the bridge publishes,
    N and N·m. applied_force_base_n (n, 3): the force the model applies at the UIP, N.
    fill (n,): buffer fill, samples. streamer_state (n,): StreamerState names' index.
    sample_sent_s (m,), sample_position_base_m (m, 3), sample_sim_time_s (m,): every reference
    sample mbs_sim sent (robot time), its UIP position and simulation time (empty when run
    without `keep_samples`).
    counters: the loop's counters at the end (underruns, late, duplicates, dropped, rejected,
    clamps, skipped, errors, ring_dropped). last_error: the robot's last error ('' if none).
    events: (robot time s, level, text) of what mbs_sim logged. links: each link's counts.
    model_start_s: when the model started (NaN if never). user_wrench_sent: replayed
    wrenches sent. wall_s: wall time the run took (not part of the deterministic result).
    """

    t_s: Array
    reference_base_m: Array
    measured_base_m: Array
    twist_base: Array
    published_wrench_base: Array
    applied_force_base_n: Array
    fill: NDArray[np.int64]
    streamer_state: NDArray[np.int64]
    sample_sent_s: Array
    sample_position_base_m: Array
    sample_sim_time_s: Array
    counters: dict[str, int]
    last_error: str
    events: tuple[tuple[float, str, str], ...]
    links: dict[str, LinkStats]
    model_start_s: float
    user_wrench_sent: int
    wall_s: float
    samples: tuple[ReferenceSample, ...] = ()
    """every sample sent, in order (kept when `keep_messages`)"""
    bridge_published: tuple[tuple[str, Array, str], ...] = ()
    """(topic, the loop's state record at that tick, last error) of every pose, wrench and
    status the bridge node published (kept when `keep_messages`)"""
    user_wrench_late: int = 0
    """user wrenches that reached the bridge after they were due (stamp + user_wrench_delay_s)"""
    streamer_stats: StreamerStats | None = None
    """the loop's streamer statistics at the end (its last stop ramp's plan among them)"""

    @property
    def fault(self) -> str:
        """The robot's fault by name ('' if the run had none)."""
        return self.last_error if self.counters["errors"] else ""

    def series(self) -> dict[str, Array]:
        """Every deterministic array, by name (for comparisons and the recording)."""
        return {name: np.asarray(getattr(self, name)) for name in (
            "t_s", "reference_base_m", "measured_base_m", "twist_base", "published_wrench_base",
            "applied_force_base_n", "fill", "streamer_state", "sample_sent_s",
            "sample_position_base_m", "sample_sim_time_s")}


COUNTERS = ("underruns", "late", "duplicates", "dropped", "rejected", "clamps", "skipped",
            "errors", "ring_dropped", "missed_ticks")
"""The loop's counters a run reports, by their names in loop_layout.STATE_DTYPE."""


class RobotRig(Protocol):
    """A robot other than the mock for :func:`run`: a started stepped backend whose clock
    advances 1 ms per command (franky-sim in lockstep: ``harness/fr3_lockstep.py``)."""

    @property
    def backend(self) -> RobotBackend: ...

    @property
    def clock(self) -> Callable[[], int]: ...


class _Clock:
    def __init__(self, now_ns: int = 0) -> None:
        self.now_ns = now_ns

    def __call__(self) -> int:
        return self.now_ns


def _user_wrenches(scenario: Scenario) -> tuple[NDArray[np.int64], Array]:
    """(due ns after the replay starts, wrench (k, 6)) of the scenario's recording, converted
    as effort_replay converts it (sign −1, offset of the first 0.5 s removed)."""
    if scenario.user_wrench_file is None:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 6))
    from exucobot_bridge.nodes.effort_replay import convert_wrenches, load_wrenches
    from exucobot_bridge.recording.replay_schedule import ReplayConfig, plan_replay
    from exucobot_bridge.recording.session_reader import RecordedMessage
    loaded, decoded = load_wrenches(scenario.user_wrench_file, "/franka/external_wrench", False)
    messages = cast("list[RecordedMessage]", loaded)  # load_wrenches returns the messages
    schedule = plan_replay(messages, ReplayConfig())
    convert_wrenches(decoded, -1.0, 0.5)
    by_id = {id(m): d for m, d in zip(messages, decoded, strict=True)}
    values = np.array([[w.wrench.force.x, w.wrench.force.y, w.wrench.force.z,
                        w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z]
                       for w in (by_id[id(m)] for m in schedule.messages)])
    return np.round(schedule.due_s * 1e9).astype(np.int64), values


def run(scenario: Scenario, keep_messages: bool = False,
        on_second: Callable[[int], None] | None = None, tick_every: int = 1,
        on_tick: Callable[[int, Array], None] | None = None,
        rig: RobotRig | CallbackLockstep | None = None, keep_samples: bool = True) -> SystemRun:
    """Run `scenario`; see the module docstring. A robot fault ends nothing: it is counted and
    named in the result (`fault`), and the run goes on as the system would.

    keep_messages: keep every sample and every message the bridge published, for a recording
    (harness/run_recording.py). on_second: called with the robot second after each simulated
    second (progress, memory sampling in a soak). tick_every: keep every n-th tick's row of
    the per-tick series (a long soak need not keep 1 kHz series). on_tick: called after every
    loop tick with the robot time since the start (ns) and the loop's state record (read it,
    do not keep it: it is rewritten every tick). rig: drive this robot instead of the mock
    (the scenario's loop backend must be the rig's, e.g. fr3); its clock must advance 1 ms per
    tick — a tick it did not is counted in `counters['missed_ticks']`. A callback-driven
    backend (panda) comes in a `CallbackLockstep` (harness/callback_lockstep.py): the loop then
    runs as on the robot, `ControlLoop.run` served one robot tick per harness tick, and the
    run ends with the loop's stop ramp and motion_finished (not part of the series).
    keep_samples: keep the series of the samples sent (`sample_*`, growing with the run); a
    soak that measures its process's memory leaves them empty, so its memory is the system's,
    not this record's."""
    if not isinstance(tick_every, int) or tick_every < 1:
        raise ConfigError(f"tick_every={tick_every!r} must be a whole number >= 1")
    started = time.perf_counter()
    sc = scenario
    loop_config = replace(sc.loop, realtime=False, scripted_push=sc.push,
                          mock=sc.loop.mock if sc.loop.mock.seed else
                          replace(sc.loop.mock, seed=int(sc.seed)))
    if (rig is None) != (sc.loop.backend == "mock"):
        raise ConfigError(f"scenario loop.backend={sc.loop.backend!r} "
                          + ("needs a robot rig (harness/fr3_lockstep.py)" if rig is None else
                             "with a robot rig: set the rig's backend (e.g. fr3)"))
    robot_clock = _Clock()
    channels = LoopChannels(memoryview(bytearray(regions().total)))
    clock: Callable[[], int] = robot_clock if rig is None else rig.clock
    loop = ControlLoop(loop_config, MockPanda(loop_config.mock) if rig is None else rig.backend,
                       channels, wall_ns=clock, monotonic_ns=clock, sleep=lambda _s: None)
    callback_rig = rig if isinstance(rig, CallbackLockstep) else None
    if callback_rig is not None:
        callback_rig.attach(loop)
    step_loop = loop.tick if callback_rig is None else callback_rig.tick
    t0_ns = loop.state.time_ns
    robot_clock.now_ns = t0_ns
    sim_clock = _Clock(t0_ns)
    model = InteractiveModel.load(sc.model, dict(sc.model_params), sc.model_config)
    session = SimSession(model, EffortFilter(sc.effort), sc.session, sim_clock)
    rotation = model.rotation_base_from_mbs
    links: dict[str, Link[Any]] = {name: Link(getattr(sc.links, name), link_rng(sc.seed, i), name)
                                   for i, name in enumerate(LINK_NAMES)}
    reference_intake = ReferenceIntake(FRAME)
    user_wrench_intake = UserWrenchIntake.from_config(loop_config)
    user_due_ns, user_values = _user_wrenches(sc)
    user_start_ns: int | None = None
    user_next = 0

    n = round(sc.duration_s * 1000.0)
    rows = -(-n // tick_every)
    reference, measured = np.zeros((rows, 3)), np.zeros((rows, 3))
    twist, published = np.zeros((rows, 6)), np.zeros((rows, 6))
    force = np.zeros((rows, 3))
    fill, state = np.zeros(rows, dtype=np.int64), np.zeros(rows, dtype=np.int64)
    sent_s: list[float] = []
    sent_pos: list[tuple[float, float, float]] = []
    sent_sim: list[float] = []
    events: list[tuple[float, str, str]] = []
    samples: list[ReferenceSample] = []
    published_rows: list[tuple[str, Array, str]] = []
    topics = {"pose": "/franka/ee_pose", "wrench": "/franka/external_wrench",
              "status": "/franka/status"}
    record = np.zeros(L.STATE_WORDS)
    ints = record.view(np.int64)
    periods = {"sample": round(1e9 / sc.session.sample_rate_hz),
               "pose": round(1e9 / sc.pose_rate_hz), "wrench": round(1e9 / sc.wrench_rate_hz),
               "status": round(1e9 / sc.status_rate_hz)}
    next_sim_tick_ns = 0  # on the simulation PC's clock, since the start
    next_pub = {"pose": 0, "wrench": 0, "status": 0}
    ticks = TickBacklog(L.TICK_WORDS, L.S_ROBOT_TIME_NS)
    wrench_fill = ticks.fill(periods["wrench"])
    stalls = [(round(s.start_s * 1e9), round((s.start_s + s.duration_s) * 1e9))
              for s in sc.sim_stalls]

    def log(now_s: float, event: LogEvent | None) -> None:
        if event is not None:
            events.append((now_s, event.level, event.text))

    for k in range(n):
        now_ns = k * CONTROL_PERIOD_NS  # robot time since the start
        robot_clock.now_ns = t0_ns + now_ns  # the mock's; a rig's robot keeps its own
        sim_ns = round(now_ns * (1.0 + sc.clock_skew))
        sim_clock.now_ns = t0_ns + sim_ns
        now_s = now_ns * 1e-9
        # --- deliveries into the bridge: its node's intake decides, then the loop's rings
        for sample in links["reference"].deliver(now_ns):
            # one simulation run here: its stream never changes, nothing to re-synchronise
            if (reference_intake.offer(sample.sequence, FRAME, now_s).accept
                    and not channels.ring.push(sample)):
                reference_intake.refused_by_ring()
        for due_ns, wrench in links["user_wrench"].deliver(now_ns):
            decision = user_wrench_intake.offer(wrench, t0_ns + due_ns, robot_clock.now_ns)
            if decision.send_ns is not None:
                channels.user_wrench.push(decision.send_ns, wrench)
        # --- deliveries into mbs_sim
        for frame, position in links["pose"].deliver(now_ns):
            if session.needs_start_pose:
                log(now_s, session.on_pose(frame, position, sim_clock.now_ns))
        for frame, wrench in links["wrench"].deliver(now_ns):
            log(now_s, session.on_wrench(frame, wrench, sim_clock.now_ns))
        for mode, last_error in links["status"].deliver(now_ns):
            log(now_s, session.on_robot_status(mode, last_error))
        # --- mbs_sim's sample timer (an executor stall delays it; it then fires once)
        if sim_ns >= next_sim_tick_ns and not any(a <= sim_ns < b for a, b in stalls):
            while next_sim_tick_ns <= sim_ns:
                next_sim_tick_ns += periods["sample"]
            tick = session.tick(sim_clock.now_ns, 0)
            for event in tick.events:
                log(now_s, event)
            for sample in tick.samples:
                links["reference"].send(now_ns, sample)
                if keep_samples:
                    sent_s.append(now_s)
                    sent_pos.append(sample.position_base_m)
                    sent_sim.append(sample.sim_time_s)
                if keep_messages:
                    samples.append(sample)
            if tick.samples and user_start_ns is None and len(user_due_ns):
                user_start_ns = now_ns + round(sc.user_wrench_start_s * 1e9)
        # --- the replayer
        while (user_start_ns is not None and user_next < len(user_due_ns)
               and user_start_ns + user_due_ns[user_next] <= now_ns):
            due_ns = int(user_start_ns + user_due_ns[user_next])
            links["user_wrench"].send(now_ns, (due_ns, user_values[user_next].copy()))
            user_next += 1
        # --- the 1 kHz loop
        step_loop()
        channels.state.read_into(record)
        # --- the bridge node's publishers
        for name in ("pose", "wrench", "status"):
            if now_ns >= next_pub[name]:
                next_pub[name] += periods[name]
                if keep_messages:
                    published_rows.append((topics[name], record.copy(),
                                           channels.read_text()["last_error"]))
                if name == "pose":
                    links["pose"].send(now_ns, (FRAME,
                                                record[L.S_POS:L.S_POS + 3].copy()))
                elif name == "wrench":  # the node's gap fill (one wrench when on time)
                    ticks.add(channels.tick_history.drain())
                    for words in wrench_fill.take(record[:L.TICK_WORDS].copy()):
                        links["wrench"].send(now_ns, (FRAME,
                                                      words[L.S_WRENCH:L.S_WRENCH + 6].copy()))
                else:
                    links["status"].send(now_ns, (L.ROBOT_MODES[int(ints[L.S_MODE])],
                                                  channels.read_text()["last_error"]))
        if on_tick is not None:
            on_tick(now_ns, record)
        if k % tick_every == 0:
            row = k // tick_every
            reference[row] = record[L.S_REF_POS:L.S_REF_POS + 3]
            measured[row] = record[L.S_POS:L.S_POS + 3]
            twist[row] = record[L.S_TWIST:L.S_TWIST + 6]
            published[row] = record[L.S_WRENCH:L.S_WRENCH + 6]
            fill[row], state[row] = ints[L.S_FILL], ints[L.S_STATE]
            force[row] = rotation @ model.applied_force_mbs_n
        if on_second is not None and (k + 1) % 1000 == 0:
            on_second((k + 1) // 1000)
    if callback_rig is not None:
        callback_rig.finish()
    model.close()
    final = L.state_fields(record)
    counters = {name: int(final[name]) for name in COUNTERS}
    start_events = [t for t, _, text in events if text.endswith("simulation running")]
    return SystemRun(
        np.asarray(np.arange(0, n, tick_every) * 1e-3, dtype=np.float64), reference, measured,
        twist,
        published, force, fill, state,
        np.array(sent_s), np.array(sent_pos).reshape(-1, 3), np.array(sent_sim), counters,
        channels.read_text()["last_error"], tuple(events),
        {name: link.stats for name, link in links.items()},
        start_events[0] if start_events else float("nan"), user_next,
        time.perf_counter() - started, tuple(samples), tuple(published_rows),
        user_wrench_intake.arrivals.late, loop.streamer.stats)


def runs_identical(a: SystemRun, b: SystemRun) -> bool:
    """Bit-identical series, counters and events (wall time aside)."""
    sa, sb = a.series(), b.series()
    return (all(np.array_equal(sa[k], sb[k]) for k in sa) and a.counters == b.counters
            and a.events == b.events and a.last_error == b.last_error)
