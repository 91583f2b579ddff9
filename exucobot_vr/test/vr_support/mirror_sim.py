"""The VR mirror in simulated time: mbs_sim's state schedule, a seeded link, the real FrameClock
(and its StateGate), one process, a virtual clock in integer ns.

mbs_sim publishes MbsState on its sample ticks (200 Hz, the first 5 ms after the start): a state
goes out on the first tick at or after its due time, and due times advance by the state period,
so 100 Hz gives a state every 10 ms and 60 Hz intervals of 15, 15, 20 ms (60 Hz on average). The
publish stamp is the tick's time. (``state_stamps_ns`` applies SimSession's StateSchedule on a model
paced to the virtual clock; test_frames_behind_in_simulated_time.py checks it against a SimSession.)

Each state crosses a :class:`~exucobot_bridge.harness.transport.Link` (delay, loss, stalls,
reordering from the scenario's seed) and is offered to the frame clock when it arrives; frames
are drawn every 1 / vr_fps from ``frame_phase_ns`` on, each recording the state it shows.

Arrival times are exact for a link of fixed delay (its arrivals are events of the run). On a
link whose delay varies, a state is offered at the first event (a publish or a frame) at or
after its arrival: which state a frame shows is still exact, the receive time is late by up to
one event spacing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from exucobot_bridge.harness.transport import Link, LinkConfig, link_rng
from exucobot_bridge.simulation.state_schedule import StateSchedule
from exucobot_vr.scene.frame_clock import Arrival, FrameClock, FrameClockConfig, FrameCounters
from exucobot_vr.scene.state_gate import GateCounters

SAMPLE_PERIOD_NS = 5_000_000
"""mbs_sim's sample period (200 Hz): states go out on these ticks."""
NO_STATE = -1
"""shown_step / shown_stamp_ns of a frame before the first state."""


def state_stamps_ns(state_rate_hz: float, duration_ns: int) -> np.ndarray:
    """Publish stamps (ns) of mbs_sim's states over ``duration_ns``: its rule, on its ticks."""
    schedule = StateSchedule(state_rate_hz)
    ticks_ns = np.arange(1, duration_ns // SAMPLE_PERIOD_NS + 1) * SAMPLE_PERIOD_NS
    return np.array([t for t in ticks_ns if schedule.due(t * 1e-9)], dtype=np.int64)


@dataclass(frozen=True)
class MirrorScenario:
    """state_rate_hz: mbs_sim's state rate. vr_fps: the frame rate. link: the state stream's
    transport. seed: the link's seed. duration_s: simulated time. frame_phase_ns: the first
    frame's time (states start at 0). stale_after_s: vr_sync's stale_after_s (the lease)."""

    state_rate_hz: float
    vr_fps: float
    link: LinkConfig
    seed: int
    duration_s: float = 60.0
    frame_phase_ns: int = 7_000_000
    stale_after_s: float = 1.0
    apply_on_arrival: bool = True


@dataclass(frozen=True)
class MirrorRun:
    """frames (n, 3) int64: frame_ns, shown_step, shown_stamp_ns (NO_STATE before the first).
    stamps_ns: every published state's stamp, its step is its index; delivered: whether the
    link ever delivered it (bool, same length). stale: (frame_ns, stale) of every stale change.
    """

    scenario: MirrorScenario
    frames: np.ndarray
    stamps_ns: np.ndarray
    delivered: np.ndarray
    gate: GateCounters
    clock: FrameCounters
    stale: list[tuple[int, bool]] = field(default_factory=list)

    @property
    def frame_period_ns(self) -> int:
        return FrameClockConfig.at_fps(self.scenario.vr_fps, 1.0).frame_period_ns


def run_mirror(scenario: MirrorScenario) -> MirrorRun:
    """Run the scenario from 0 to duration_s of simulated time."""
    duration_ns = round(scenario.duration_s * 1e9)
    stamps = state_stamps_ns(scenario.state_rate_hz, duration_ns)
    config = FrameClockConfig.at_fps(scenario.vr_fps, scenario.stale_after_s,
                                     scenario.apply_on_arrival)
    clock: FrameClock[int] = FrameClock(config)
    link: Link[int] = Link(scenario.link, link_rng(scenario.seed, 0), "mbs_state")
    frame_times = np.arange(scenario.frame_phase_ns, duration_ns + 1, config.frame_period_ns,
                            dtype=np.int64)
    events = {int(t) for t in stamps} | {int(t) for t in frame_times}
    c = scenario.link
    if c.delay_sigma_s == 0.0:  # a fixed delay: its arrivals are events too
        fixed_ns = round(min(max(c.delay_mean_s, c.delay_min_s), c.delay_max_s or np.inf) * 1e9)
        events |= {int(t) + fixed_ns for t in stamps}
    events |= {round((s.start_s + s.duration_s) * 1e9) for s in c.stalls}
    frame_set = {int(t) for t in frame_times}
    delivered = np.zeros(len(stamps), dtype=bool)
    rows: list[tuple[int, int, int]] = []
    stale: list[tuple[int, bool]] = []
    next_send = 0
    for now_ns in sorted(e for e in events if e <= duration_ns):
        while next_send < len(stamps) and stamps[next_send] <= now_ns:
            link.send(int(stamps[next_send]), next_send)
            next_send += 1
        for step in link.deliver(now_ns):
            delivered[step] = True
            stamp = int(stamps[step])
            clock.receive(Arrival(step, stamp, now_ns, stamp * 1e-9, step))
        if now_ns in frame_set:
            frame = clock.frame(now_ns)
            shown = frame.shown
            rows.append((now_ns, NO_STATE if shown is None else shown.step,
                         NO_STATE if shown is None else shown.stamp_ns))
            if frame.stale_change is not None:
                stale.append((now_ns, frame.stale_change.stale))
    for step in link.deliver(duration_ns + 10**12):  # in flight at the end: not lost
        delivered[step] = True
    return MirrorRun(scenario, np.array(rows, dtype=np.int64).reshape(-1, 3), stamps,
                     delivered, clock.gate_counters, clock.counters, stale)


def longest_loss_run(delivered: np.ndarray) -> int:
    """The most consecutive states the link never delivered."""
    longest = current = 0
    for ok in delivered:
        current = 0 if ok else current + 1
        longest = max(longest, current)
    return longest


def next_delivered_stamp_ns(run: MirrorRun, steps: np.ndarray) -> np.ndarray:
    """For each step, the stamp of the first later state the link delivered (float, inf if
    none): the state whose arrival ends the shown one's time on screen."""
    delivered_steps = np.nonzero(run.delivered)[0]
    index = np.searchsorted(delivered_steps, steps, side="right")
    out = np.full(len(steps), np.inf)
    inside = index < len(delivered_steps)
    out[inside] = run.stamps_ns[delivered_steps[index[inside]]]
    return out
