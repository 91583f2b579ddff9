"""The mirror's frames-behind bound in simulated time: mbs_sim's state schedule, a seeded lossy
link with the two-machine test's 5 % loss and 20 ms delay, the real FrameClock and StateGate at
vr_fps on a virtual clock (vr_support/mirror_sim.py). Nothing here reads a clock, so the verdict
cannot depend on the machine's load, and the same seed gives the same frames bit for bit.

Frames behind (``frames_behind``): (frame time - the shown state's publish stamp - the link's
fixed delay d) / frame period F. With a fixed delay the link delivers in order, and a frame at t
shows the newest delivered state with stamp + d <= t (checked exactly below). The next
delivered state, stamped s_next, has not arrived (s_next + d > t), so a frame showing the state
stamped s is 0 <= frames behind < (s_next - s) / F: below the gap between two delivered states.
A gap is 1 + L state intervals when L states in a row were lost, so over a run the worst frame is
below the longest span of 1 + L_max intervals / F, and, as some frame falls within the last frame
period of the longest gap, no more than one frame below the longest gap.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from vr_support.mirror_sim import (
    NO_STATE,
    MirrorRun,
    MirrorScenario,
    longest_loss_run,
    next_delivered_stamp_ns,
    run_mirror,
    state_stamps_ns,
)

from exucobot_bridge.effort import EffortFilter, EffortFilterConfig
from exucobot_bridge.harness.transport import THESIS_NETWORK, LinkConfig, StallWindow
from exucobot_bridge.model import InteractiveModel
from exucobot_bridge.simulation.sim_session import SimSession, SimSessionConfig
from exucobot_vr.scene.frame_clock import frames_behind

DELAY_NS = 20_000_000
LOSS = 0.05
TWO_MACHINE_LINK = LinkConfig(delay_mean_s=DELAY_NS * 1e-9, loss_probability=LOSS)
"""The two-machine test's link: 5 % loss, 20 ms fixed delay (the relay)."""
VR_FPS = 60.0
SEED = 12
PHASES_NS = tuple(range(0, 17_000_000, 2_000_000))
"""First-frame times against the first state: the frame and state clocks are not aligned, and
at 60 Hz states the figures depend on the phase."""


def _scenario(state_rate_hz: float, link: LinkConfig = TWO_MACHINE_LINK, seed: int = SEED,
              frame_phase_ns: int = 7_000_000, apply_on_arrival: bool = True) -> MirrorScenario:
    return MirrorScenario(state_rate_hz, VR_FPS, link, seed, duration_s=30.0,
                          frame_phase_ns=frame_phase_ns, apply_on_arrival=apply_on_arrival)


def _showing(run: MirrorRun) -> np.ndarray:
    """The frames that show a state (all but those before the first arrival)."""
    return run.frames[run.frames[:, 1] != NO_STATE]


def _behind(run: MirrorRun, link_delay_ns: int = DELAY_NS) -> np.ndarray:
    f = _showing(run)
    return np.array([frames_behind(int(t), int(s), run.frame_period_ns, link_delay_ns)
                     for t, s in zip(f[:, 0], f[:, 2], strict=True)])


def _longest_interval_ns(stamps_ns: np.ndarray, states: int) -> int:
    """The longest time spanned by ``states`` consecutive state intervals."""
    intervals = np.diff(stamps_ns)
    spans = np.convolve(intervals, np.ones(states, dtype=np.int64), mode="valid")
    return int(spans.max())


def _arrivals_ns(run: MirrorRun, delay_ns: int) -> np.ndarray:
    """When each state reaches vr_sync on a fixed-delay link (held to a stall's end)."""
    due = run.stamps_ns + delay_ns
    for stall in run.scenario.link.stalls:
        start, end = round(stall.start_s * 1e9), round((stall.start_s + stall.duration_s) * 1e9)
        due = np.where((due >= start) & (due < end), end, due)
    return due


def _newest_delivered_step(run: MirrorRun, delay_ns: int) -> np.ndarray:
    """For every frame, the newest delivered state that had arrived (NO_STATE if none)."""
    steps = np.nonzero(run.delivered)[0]
    arrivals = _arrivals_ns(run, delay_ns)[steps]
    index = np.searchsorted(arrivals, run.frames[:, 0], side="right") - 1
    return np.where(index >= 0, steps[np.maximum(index, 0)], NO_STATE)


class _VirtualClock:
    now_ns = 0

    def __call__(self) -> int:
        return self.now_ns


@pytest.mark.parametrize("state_rate_hz", [100.0, 60.0])
def test_the_states_go_out_when_mbs_sims_session_says_they_are_due(state_rate_hz: float) -> None:
    """The harness's schedule is SimSession's (mbs_sim's core), paced by the same clock."""
    clock = _VirtualClock()
    session = SimSession(InteractiveModel.load("pendulum"),
                         EffortFilter(EffortFilterConfig(calibration_samples=2)),
                         SimSessionConfig(state_rate_hz=state_rate_hz), clock)
    session.on_pose("panda_link0", (0.3, 0.0, 0.5), 0)
    for force_n in (0.0, 0.01):  # the untouched robot's wrench, for the calibration
        session.on_wrench("panda_link0", [force_n] * 6, 0)
    due_ns = []
    for tick in range(401):  # 2 s
        clock.now_ns = tick * 5_000_000
        if session.tick(clock.now_ns).state_due:
            due_ns.append(clock.now_ns)
    assert np.array_equal(due_ns, state_stamps_ns(state_rate_hz, 2_000_000_000))
    assert abs(len(due_ns) - 2 * state_rate_hz) <= 1, "not state_rate_hz on average"


@pytest.mark.parametrize("state_rate_hz", [100.0, 60.0])
def test_every_frame_shows_the_newest_state_the_lossy_link_has_delivered(
        state_rate_hz: float) -> None:
    run = run_mirror(_scenario(state_rate_hz))
    assert run.delivered.sum() < 0.97 * len(run.delivered), "the link lost (almost) nothing"
    expected = _newest_delivered_step(run, DELAY_NS)
    wrong = np.nonzero(run.frames[:, 1] != expected)[0]
    assert len(wrong) == 0, (f"{len(wrong)} of {len(run.frames)} frames show another state, "
                             f"first at {run.frames[wrong[0], 0] * 1e-9:.4f} s: step "
                             f"{run.frames[wrong[0], 1]}, newest delivered {expected[wrong[0]]}")


@pytest.mark.parametrize("frame_phase_ns", PHASES_NS)
@pytest.mark.parametrize("state_rate_hz", [100.0, 60.0])
def test_each_frame_is_behind_by_less_than_the_gap_to_the_next_delivered_state(
        state_rate_hz: float, frame_phase_ns: int) -> None:
    """Per frame: 0 <= frames behind < (s_next - s) / F. Over the run: the worst frame is within
    one frame below the longest gap, which is at most the longest span of 1 + L_max state
    intervals (L_max states lost in a row)."""
    run = run_mirror(_scenario(state_rate_hz, frame_phase_ns=frame_phase_ns))
    f = _showing(run)
    behind = _behind(run)
    gap_frames = (next_delivered_stamp_ns(run, f[:, 1]) - f[:, 2]) / run.frame_period_ns
    assert behind.min() >= 0.0, "a frame showed a state before the link delivered it"
    over = np.nonzero(behind >= gap_frames)[0]
    assert len(over) == 0, (f"{len(over)} frames behind by the gap to the next delivered state "
                            f"or more; first at {f[over[0], 0] * 1e-9:.4f} s: "
                            f"{behind[over[0]]:.3f} >= {gap_frames[over[0]]:.3f} frames")
    lost_in_a_row = longest_loss_run(run.delivered)
    bound = _longest_interval_ns(run.stamps_ns, 1 + lost_in_a_row) / run.frame_period_ns
    delivered = run.stamps_ns[run.delivered]
    longest_gap = float(np.diff(delivered).max()) / run.frame_period_ns
    print(f"{state_rate_hz:g} Hz states, first frame at {frame_phase_ns * 1e-6:.0f} ms: worst "
          f"{behind.max():.3f} frames, longest gap {longest_gap:.3f} frames, bound "
          f"{bound:.3f} frames ({lost_in_a_row} states lost in a row at most)")
    assert longest_gap - 1.0 <= behind.max() < longest_gap <= bound


@pytest.mark.parametrize("state_rate_hz", [100.0, 60.0])
def test_the_99th_percentile_is_below_one_lost_state_and_at_100_hz_within_two_frames(
        state_rate_hz: float) -> None:
    """A frame beyond the longest span of two state intervals (one lost state) needs two states
    lost in a row: 0.05^2 = 0.25 % of the states, and such a frame lies in the last part of its
    gap only, so the 99th percentile over every frame phase stays below that span: 20 ms = 1.2
    frames at 100 Hz (the two-machine test's 2-frame bound), 35 ms = 2.1 frames at 60 Hz, whose
    intervals are 20, 15, 15 ms (a 60 Hz two-PC setup does not meet the 2-frame bound)."""
    p99 = []
    for phase_ns in PHASES_NS:
        run = run_mirror(_scenario(state_rate_hz, frame_phase_ns=phase_ns))
        p99.append(float(np.percentile(_behind(run), 99)))
    stamps = state_stamps_ns(state_rate_hz, 1_000_000_000)
    one_lost_frames = _longest_interval_ns(stamps, 2) / (1e9 / VR_FPS)
    print(f"{state_rate_hz:g} Hz states, {LOSS:.0%} loss, {DELAY_NS * 1e-6:.0f} ms: p99 "
          f"{min(p99):.3f}-{max(p99):.3f} frames over {len(p99)} frame phases (bound "
          f"{one_lost_frames:.3f})")
    assert max(p99) < one_lost_frames, p99
    if state_rate_hz == 100.0:
        assert max(p99) <= 2.0


def test_the_same_seed_gives_bit_identical_frames_and_another_seed_does_not() -> None:
    first, again = run_mirror(_scenario(60.0)), run_mirror(_scenario(60.0))
    other = run_mirror(_scenario(60.0, seed=SEED + 1))
    assert first.frames.tobytes() == again.frames.tobytes()
    assert first.delivered.tobytes() == again.delivered.tobytes()
    assert (first.gate, first.clock, first.stale) == (again.gate, again.clock, again.stale)
    assert first.frames.tobytes() != other.frames.tobytes()


def test_a_link_slower_than_the_model_breaks_the_bound() -> None:
    """The comparison can fail: 40 ms on the wire judged as the model's 20 ms."""
    slow = LinkConfig(delay_mean_s=0.040, loss_probability=LOSS)
    run = run_mirror(_scenario(100.0, link=slow))
    f = _showing(run)
    gap_frames = (next_delivered_stamp_ns(run, f[:, 1]) - f[:, 2]) / run.frame_period_ns
    behind = _behind(run, link_delay_ns=DELAY_NS)
    assert np.mean(behind >= gap_frames) > 0.5
    assert np.percentile(behind, 99) > 2.0
    assert np.any(run.frames[:, 1] != _newest_delivered_step(run, DELAY_NS))


def test_applying_at_the_next_frame_shows_the_same_state_in_every_frame_as_on_arrival() -> None:
    link = dataclasses.replace(THESIS_NETWORK, loss_probability=LOSS)
    on_arrival = run_mirror(_scenario(60.0, link=link))
    at_frame = run_mirror(_scenario(60.0, link=link, apply_on_arrival=False))
    assert on_arrival.frames.tobytes() == at_frame.frames.tobytes()
    assert at_frame.clock.skipped_states > 0, "no frame had two states to choose from"


def test_on_the_thesis_network_reordered_states_are_never_shown_and_the_bound_adds_its_max_delay(
        ) -> None:
    """Delays of mean 10 ms, sigma 8 ms, up to 71 ms reorder states: the gate drops the late
    ones, shown steps never go back, and a frame shows the state stamped s while the next
    delivered one (s_next, delay d_next <= 71 ms) has not arrived: age < s_next - s + 71 ms."""
    link = dataclasses.replace(THESIS_NETWORK, loss_probability=LOSS)
    run = run_mirror(_scenario(100.0, link=link))
    f = _showing(run)
    assert run.gate.out_of_order > 10, run.gate
    assert np.all(np.diff(f[:, 1]) >= 0), "a frame showed an older state than the one before"
    age_ns = f[:, 0] - f[:, 2]
    bound_ns = next_delivered_stamp_ns(run, f[:, 1]) - f[:, 2] + round(link.delay_max_s * 1e9)
    assert np.all(age_ns >= 0) and np.all(age_ns < bound_ns)
    behind = _behind(run, link_delay_ns=0)
    print(f"thesis network + {LOSS:.0%} loss, 100 Hz states: frames behind the stamp p50 / p99 "
          f"/ max {np.percentile(behind, 50):.2f} / {np.percentile(behind, 99):.2f} / "
          f"{behind.max():.2f}; {run.gate.out_of_order} reordered states dropped")


def test_a_cut_link_is_stale_from_the_first_frame_after_stale_after_s_and_recovers_at_once(
        ) -> None:
    """The link holds every state for 3 s (a cut, then the held states arrive together)."""
    link = dataclasses.replace(TWO_MACHINE_LINK, stalls=(StallWindow(10.0, 3.0),))
    run = run_mirror(_scenario(100.0, link=link))
    arrivals = _arrivals_ns(run, DELAY_NS)[run.delivered]
    last_before_ns = int(arrivals[arrivals < 10_000_000_000].max())
    frames_ns = run.frames[:, 0]
    first_stale_ns = int(frames_ns[frames_ns - last_before_ns > 1_000_000_000].min())
    first_live_ns = int(frames_ns[frames_ns >= 13_000_000_000].min())
    first_state_ns = int(frames_ns[run.frames[:, 1] != NO_STATE].min())
    assert run.stale == [(int(frames_ns[0]), True), (first_state_ns, False),
                         (first_stale_ns, True), (first_live_ns, False)]
    assert run.gate.stale_episodes == 1
    assert np.array_equal(run.frames[:, 1], _newest_delivered_step(run, DELAY_NS))
