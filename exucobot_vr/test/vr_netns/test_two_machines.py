"""Two machines on one: mbs_sim + mock Panda in one network namespace, vr_sync in another,
joined by a veth pair; DDS without a master, localhost-only discovery plus a static peer (the
README's two-PC setup). With 5 % packet loss (nftables numgen drop) and 20 ms delay (a relay in
the harness) the states cross the link intact and are applied in step order; over a cut link
the mirror shows stale and recovers when the link is back; the robot loop, which never crosses
the link, gets no error.

Only contracts that no machine load can break are judged here. How many frames the mirror is
behind the simulation under this loss and delay is a precision claim: it is asserted in
simulated time (vr_scene/test_frames_behind_in_simulated_time.py); this test prints the figure
it measured."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from vr_support.netns import BIN, DDS_VARIABLES, NetnsPair, netns_pair, netns_process
from vr_support.processes import private_dir, read_frames, thesis_lab_config

from exucobot_bridge.harness.dds_domain import fresh_domain
from exucobot_bridge.harness.processes import default_config
from exucobot_vr.scene.frame_clock import frames_behind

pytestmark = pytest.mark.dds

SUPPORT = Path(__file__).resolve().parents[1] / "vr_support"
DELAY_S = 0.020
LOSS_PERCENT = 5
FRAME_NS = round(1e9 / 60.0)
CLEAN_S, LOSSY_S, BLOCKED_S, AFTER_S = 1.5, 6.0, 2.5, 2.5
START_S = 300.0
"""How long vr_sync may take to start and to place the model: a wait, not a verdict."""
STALE_AFTER_S = 1.0
"""vr_sync's stale_after_s (its liveliness lease, thesis_lab.yaml leaves it at the default)."""
STATE_RATE_HZ = 100.0
"""States at 100 Hz, as the README's two-PC setup runs them: a lost state costs 10 ms, not up to
20 ms as at 60 Hz (intervals of 20, 15, 15 ms), and the mirror stays within 2 frames of the
simulation at the 99th percentile (asserted in simulated time)."""


@pytest.fixture(scope="module")
def pair() -> Iterator[NetnsPair]:
    with netns_pair() as p:
        yield p


def _wait_log(path: Path, text: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if text in path.read_text(errors="replace"):
            return
        time.sleep(0.1)
    raise AssertionError(f"no '{text}' in {path.name} within {timeout_s} s:\n"
                         f"{path.read_text(errors='replace')[-3000:]}")


PUBSUB = """
import os, sys, time, rclpy
from std_msgs.msg import String
from exucobot_bridge.nodes.dds_transport import use_project_transport
print(use_project_transport().describe(), flush=True)
rclpy.init(); n = rclpy.create_node('peer_' + sys.argv[1]); got = []
if sys.argv[1] == 'pub':
    p = n.create_publisher(String, '/exvr_probe', 10)
else:
    n.create_subscription(String, '/exvr_probe', got.append, 10)
end = time.time() + float(sys.argv[2])
while time.time() < end:
    if sys.argv[1] == 'pub':
        p.publish(String(data='x'))
    rclpy.spin_once(n, timeout_sec=0.05)
    if got:  # discovered: enough to judge
        break
print('received', len(got), flush=True)
n.destroy_node(); rclpy.shutdown()
os._exit(0)  # rclpy's interpreter exit can hang after a run like this; nothing is left to flush
"""
PROBE_S = {False: 3.0, True: 60.0}
"""How long the probes run: where nothing may arrive, 3 s (six of the participants' 0.5 s
announcement periods; over an opened link the first message crossed about 0.5 s after the
probes started, process start included); over an opened link, until the first message arrives
(discovery takes longer on a busy machine, never forever)."""


@pytest.mark.parametrize(("robot_pc_link", "other_host_link"), [
    pytest.param(False, False, id="no-link-configured"),
    pytest.param(True, True, id="link-configured-on-both"),
    pytest.param(False, True, id="unconfigured-robot-pc-fed-by-a-host-naming-it-as-peer"),
])
def test_only_a_configured_link_reaches_the_robot_pc(
        pair: NetnsPair, robot_pc_link: bool, other_host_link: bool) -> None:
    """The project's transport binds loopback only: a host on the link that names the robot PC
    as its static peer (and opens its own side) neither discovers nor feeds a robot PC that
    did not open the link; with the link configured on both (EXUCOBOT_DDS_INTERFACES and
    ROS_STATIC_PEERS, the README's two-PC setup) messages cross."""
    domain = fresh_domain()
    crosses = robot_pc_link and other_host_link
    procs = []
    for ns, role, link in ((pair.sim_ns, "sub", robot_pc_link),
                           (pair.vr_ns, "pub", other_host_link)):
        procs.append(subprocess.Popen(
            pair.exec_args(ns, [sys.executable, "-c", PUBSUB, role, str(PROBE_S[crosses])],
                           pair.ros_env(ns, domain, link=link)),
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env={k: v for k, v in os.environ.items() if k not in DDS_VARIABLES}))
    try:
        out = procs[0].communicate(timeout=PROBE_S[crosses] + 60)[0]
    finally:  # the publisher has done its part; a hung probe must not spin on a core
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(10)
    received = int(out.rsplit("received", 1)[1].split()[0])
    assert (received > 0) if crosses else (received == 0), out
    assert ("UDPv4 on 127.0.0.1, " + pair.sim_ip in out) if robot_pc_link else \
        ("UDPv4 on 127.0.0.1\n" in out), out


@dataclass
class LinkRun:
    """ticks (n, 2): render_ns, shown stamp_ns; frames (m, 5): vr_sync's frame log; status:
    /franka/status rows. Times (s, wall clock): t_loss_on once the loss rule is in place,
    t_end when it ends, t_cut once the link is cut, t_unblock when it is restored."""

    ticks: np.ndarray
    frames: np.ndarray
    counters: dict[str, object]
    status: list[dict[str, object]]
    t_loss_on: float
    t_end: float
    t_cut: float
    t_unblock: float
    dropped_packets: int
    vr_log: str


@pytest.fixture(scope="module")
def link_run(pair: NetnsPair) -> Iterator[LinkRun]:
    domain = fresh_domain()
    sim_env, vr_env = pair.ros_env(pair.sim_ns, domain), pair.ros_env(pair.vr_ns, domain)
    with private_dir("netns") as root, ExitStack() as stack:
        def run(ns: str, name: str, argv: list[str], env: dict[str, str]) -> Path:
            log = root / f"{name}.log"
            stack.enter_context(netns_process(pair, ns, argv, env, log))
            return log

        haptic = str(default_config())
        run(pair.sim_ns, "mock_panda", [str(BIN / "mock_panda"), "--ros-args",
                                        "--params-file", haptic], sim_env)
        run(pair.sim_ns, "status_probe",
            [sys.executable, str(SUPPORT / "status_probe.py"), str(root / "status.json")],
            sim_env)
        run(pair.sim_ns, "relay", [sys.executable, str(SUPPORT / "delay_relay.py"),
                                   "/exucobot/mbs_state", "/exucobot/mbs_state_delayed",
                                   str(DELAY_S), str(STATE_RATE_HZ)], sim_env)
        frame_log = root / "frames.json"
        vr_log = run(pair.vr_ns, "vr_sync", [
            str(BIN / "vr_sync"), "--ros-args", "--params-file", str(thesis_lab_config()),
            "-p", "state_topic:=/exucobot/mbs_state_delayed", "-p", f"frame_log:={frame_log}",
            "-p", f"state_rate_hz:={STATE_RATE_HZ}",
            # the renderer is tested under Xvfb on its own; here it would only add
            # software-GL load on two cores
            "-p", "render:=false"], vr_env)
        _wait_log(vr_log, "mirroring model", START_S)
        run(pair.sim_ns, "mbs_sim", [str(BIN / "mbs_sim"), "--ros-args", "--params-file",
                                     haptic, "-p", f"state_rate_hz:={STATE_RATE_HZ}"], sim_env)
        _wait_log(vr_log, "placed the model", START_S)
        time.sleep(CLEAN_S)
        pair.set_loss(LOSS_PERCENT)
        t_loss_on = time.time()
        time.sleep(LOSSY_S)
        t_end = time.time()
        dropped = pair.dropped_packets()
        pair.set_loss(100)  # the link is cut: the robot loop must not notice
        t_cut = time.time()
        time.sleep(BLOCKED_S)
        t_unblock = time.time()
        pair.set_loss(0)
        time.sleep(AFTER_S)
        stack.close()  # SIGINT to every process (reverse order): vr_sync writes its frame log
        frames, payload = read_frames(frame_log)
        yield LinkRun(np.array(payload["ticks"], dtype=float).reshape(-1, 2), frames,
                      payload["counters"], json.loads((root / "status.json").read_text()),
                      t_loss_on, t_end, t_cut, t_unblock, dropped,
                      vr_log.read_text(errors="replace"))


def _logged_at_s(log: str, text: str) -> list[float]:
    """Wall-clock times (s) of the ROS log lines of ``log`` that contain ``text``."""
    return [float(line.split("[")[2].split("]")[0]) for line in log.splitlines()
            if text in line and line.startswith("[")]


def _between(rows: np.ndarray, t0_s: float, t1_s: float) -> np.ndarray:
    """The rows whose first column (wall-clock ns) lies in (t0_s, t1_s)."""
    t_s = rows[:, 0] * 1e-9
    return rows[(t_s > t0_s) & (t_s < t1_s)]


def test_states_cross_the_lossy_link_intact_and_are_applied_in_step_order(
        link_run: LinkRun) -> None:
    """Intact: every state fits the local model (none refused) and carries the simulated time
    of its step (one integration step size for all); in order: steps only rise (one simulation
    run, best effort reorders, the gate never shows an older state); delayed: no state is shown
    before the relay's delay has passed since its stamp. The loss rule dropped packets."""
    run = link_run
    assert run.dropped_packets > 10, "the loss rule dropped nothing"
    c = run.counters
    assert c["mismatched"] == 0 and c["incompatible_qos"] == 0 and c["restarts"] == 0, c
    lossy = _between(run.frames, run.t_loss_on, run.t_end)
    assert len(lossy) > 0, f"no state was applied while the link lost packets: {c}"
    steps, sim_time_s = run.frames[:, 3], run.frames[:, 4]
    assert np.all(np.diff(steps) > 0), "steps must rise: a state was shown out of order"
    step_size_s = sim_time_s[steps > 0] / steps[steps > 0]
    assert np.allclose(step_size_s, step_size_s[0], rtol=1e-9), "a state's time and step differ"
    age_s = (run.frames[:, 0] - run.frames[:, 1]) * 1e-9
    # (ns as float64: 256 ns resolution)
    assert age_s.min() >= DELAY_S - 1e-6, f"a state was shown {age_s.min() * 1e3:.3f} ms after "\
                                          "its stamp, sooner than the relay's delay"
    # the precision figure, for the record only (asserted in simulated time)
    ticks = _between(run.ticks, run.t_loss_on + 0.5, run.t_end - 0.5)
    ticks = ticks[ticks[:, 1] > 0]
    behind = np.array([frames_behind(int(t), int(s), FRAME_NS, round(DELAY_S * 1e9))
                       for t, s in ticks])
    transport_ms = ((lossy[:, 2] - lossy[:, 1]) * 1e-9 - DELAY_S) * 1e3
    if len(behind):
        print(f"measured, {LOSS_PERCENT} % loss, {DELAY_S * 1e3:.0f} ms delay, "
              f"{STATE_RATE_HZ:g} Hz states, 60 Hz frames: mirror behind beyond the delay p50 / "
              f"p99 / max {np.percentile(behind, 50):.2f} / {np.percentile(behind, 99):.2f} / "
              f"{behind.max():.2f} frames over {len(behind)} frames; transport beyond the delay "
              f"p50 / p99 {np.percentile(transport_ms, 50):.1f} / "
              f"{np.percentile(transport_ms, 99):.1f} ms; {run.dropped_packets} packets "
              f"dropped; {c.get('frames')} frames drawn, {c.get('missed_frames')} due ones missed")


def test_robot_loop_gets_no_error_from_the_lossy_or_the_cut_link(link_run: LinkRun) -> None:
    """The robot loop (mbs_sim <-> bridge) stays on the simulation PC: with 5 % loss and with
    the link cut for 2.5 s it reports no error. (Whether it underruns, drops or rejects samples
    is a matter of this machine's CPU, not of the link the samples never cross: printed, not
    judged: a starved mbs_sim catches up by up to its resync_lag_s, 0.5 s, in one sample, longer
    than the bridge's max_duration_s, 0.25 s, admits.)"""
    run = link_run
    clean = [s for s in run.status if s["t"] < run.t_loss_on]
    linked = [s for s in run.status if run.t_loss_on <= s["t"] <= run.t_unblock]
    assert clean and linked, f"no /franka/status before ({len(clean)}) or during ({len(linked)})"
    errors = [s for s in linked if s["last_error"] != ""]
    assert not errors, errors[0]
    print(f"robot loop: underruns {clean[0]['underruns']} -> {clean[-1]['underruns']} (clean "
          f"{CLEAN_S:g} s), -> {linked[-1]['underruns']} (lossy {LOSSY_S:g} s + cut "
          f"{BLOCKED_S:g} s); dropped samples {clean[-1]['dropped_samples']} -> "
          f"{linked[-1]['dropped_samples']}, rejected {clean[-1]['rejected_samples']} -> "
          f"{linked[-1]['rejected_samples']}; loop period p99 "
          f"{clean[-1]['loop_period_p99'] * 1e3:.2f} / "
          f"{linked[-1]['loop_period_p99'] * 1e3:.2f} ms")


def test_cut_link_shows_stale_and_the_mirror_recovers(link_run: LinkRun) -> None:
    """Nothing crosses a cut link: every frame drawn more than stale_after_s after the cut
    shows a state stamped before it, and the view turns stale; once the link is back, states
    are applied again, newer than any before the cut, and the view is live."""
    run = link_run
    cut = _between(run.ticks, run.t_cut + STALE_AFTER_S, run.t_unblock)
    assert len(cut) > 0, "no frame was drawn while the link was cut"
    assert np.all(cut[:, 1] * 1e-9 <= run.t_cut), "a state crossed the cut link"
    assert run.counters["stale_episodes"] >= 1, run.counters
    stale_at = [t for t in _logged_at_s(run.vr_log, "stale: no MbsState for") if t > run.t_cut]
    assert stale_at, f"no stale warning after the cut:\n{run.vr_log[-3000:]}"
    live_at = [t for t in _logged_at_s(run.vr_log, "MbsState stream live") if t > stale_at[0]]
    assert live_at, f"the view never turned live after the cut:\n{run.vr_log[-3000:]}"
    after = run.frames[run.frames[:, 0] * 1e-9 > run.t_unblock]
    assert len(after) > 0, "the mirror applies no state once the link is back"
