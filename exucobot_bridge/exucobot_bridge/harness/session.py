"""One headless haptic session: mock Panda + mbs_sim as processes, observed, summarised.

Used by `make demo`, the benchmarks and the integration tests; nothing here is a mock except
the robot hardware (the mock Panda inside franka_bridge).
"""

from __future__ import annotations

import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped

from exucobot_bridge.harness.dds_domain import fresh_domain
from exucobot_bridge.harness.processes import NodeProcess, Observer, start_node
from exucobot_bridge.nodes.dds_transport import use_project_transport
from exucobot_bridge.report.metrics import format_table, session_metrics
from exucobot_bridge.report.session_data import (
    EE_POSE,
    REFERENCE,
    STATUS,
    WRENCH,
    SessionData,
    from_messages,
    header_s,
)
from exucobot_interfaces.msg import MbsState, ReferenceSample, StreamerStatus

__all__ = ["NodeExited", "SessionResult", "SessionSpec", "SessionStartMissed", "format_table",
           "run_session", "summarise"]

TOPICS = {"/franka/ee_pose": PoseStamped, "/exucobot/reference": ReferenceSample,
          "/franka/status": StreamerStatus, "/franka/external_wrench": WrenchStamped,
          "/franka/commanded_twist": TwistStamped, "/exucobot/mbs_state": MbsState,
          "/franka/user_wrench": WrenchStamped}


@dataclass(frozen=True)
class SessionSpec:
    """What to run. push_*: the scripted user push the mock robot feels (robot time, s)."""

    duration_s: float = 10.0
    push_force_n: tuple[float, float, float] = (5.0, 0.0, 0.0)
    push_start_s: float = 2.0
    push_duration_s: float = 0.3
    bridge_args: tuple[str, ...] = ()
    sim_args: tuple[str, ...] = ()
    reference_topic: str = "/exucobot/reference"
    """Where the bridge listens; a relay may sit between mbs_sim and it."""
    bridge_executable: str = "mock_panda"
    """`mock_panda`, or `franka_bridge` with `-p backend:=fr3 ...` in bridge_args."""
    extra_nodes: tuple[tuple[str, tuple[str, ...]], ...] = ()
    """(executable, ros args) started after the bridge and before mbs_sim, stopped after it
    (e.g. vr_sync); no params file."""
    record_to: Path | None = None
    """If set, a `recorder` records every topic into this MCAP (started first, stopped last)."""
    recorder_args: tuple[str, ...] = ()
    replay_file: Path | None = None
    """If set, `effort_replay` replays this recording's wrench into the mock's user input,
    `replay_delay_s` after the first reference sample and once the bridge, the observer and
    the recorder subscribe to it (set push_duration_s=0 for no scripted push besides)."""
    replay_delay_s: float = 1.0
    replay_args: tuple[str, ...] = ()
    observed_topics: tuple[str, ...] | None = None
    """The topics this process's observer records (None: all of TOPICS). It also takes what the
    start check needs: the first reference sample and pose (then it unsubscribes from those two
    unless listed here) and every replayed wrench. A session that is recorded needs no more, and
    every further subscriber costs each publishing node time in every publish."""


@dataclass
class SessionResult:
    observer: Observer
    bridge: NodeProcess
    sim: NodeProcess
    extra: list[NodeProcess] = field(default_factory=list)
    recorder: NodeProcess | None = None
    replay: NodeProcess | None = None

    def stamps_and(self, topic: str, get) -> tuple[np.ndarray, np.ndarray]:
        recs = self.observer.get(topic)
        return (np.array([r.stamp_s for r in recs]), np.array([get(r.msg) for r in recs]))


class SessionStartMissed(RuntimeError):
    """The observer did not see the session from its start, so it is no valid measurement; the
    message names what it missed. `result` holds the session as it was observed."""

    def __init__(self, message: str, result: SessionResult) -> None:
        super().__init__(message)
        self.result = result


def observed_from_the_start(result: SessionResult) -> str | None:
    """None if this observer saw the session from its start, else what it missed: the first
    reference sample, the robot's state before the simulation started, or any wrench the replay
    sent."""
    refs = result.observer.get("/exucobot/reference")
    poses = result.observer.get("/franka/ee_pose")
    if not refs or not poses:
        return "no reference samples or no poses at all"
    first = refs[0].msg.sequence
    if first > 1:
        missed = "reference sample 1" if first == 2 else f"reference samples 1 to {first - 1}"
        return f"{missed} (the first it saw was number {first})"
    if header_s(poses[0].msg) > header_s(refs[0].msg) - 0.2:
        return "the robot's poses before the simulation started (the first pose seen came later)"
    if result.replay is not None:
        sent = re.search(r"replayed (\d+) messages", result.replay.log())
        seen = len(result.observer.get("/franka/user_wrench"))
        if sent is not None and seen < int(sent[1]):
            return f"{int(sent[1]) - seen} of the {sent[1]} wrenches effort_replay sent"
    return None


def run_session(spec: SessionSpec, log_dir: Path,
                relay: list[str] | None = None) -> SessionResult:
    """Start mbs_sim and the bridge (mock), wait `duration_s` after the first reference sample,
    stop both with SIGINT. `relay`: optional extra executable + args started in between.
    Runs once: a session the observer did not see from its start raises SessionStartMissed,
    naming what it missed."""
    result = _run_session_once(spec, log_dir, relay, fresh_domain())
    missed = observed_from_the_start(result)
    if missed is not None:
        raise SessionStartMissed(f"session in {log_dir}: the observer missed {missed}", result)
    return result


def reference_subscribers(spec: SessionSpec, relay: list[str] | None) -> int:
    """How many subscriptions of mbs_sim's /exucobot/reference a session has: this observer,
    the bridge (or the relay in front of it), the recorder unless given other topics."""
    count = 1
    if relay or spec.reference_topic == "/exucobot/reference":
        count += 1
    if spec.record_to is not None:
        topics = [a for a in spec.recorder_args if a.startswith("topics:=")]
        if not topics or "/exucobot/reference" in topics[0]:
            count += 1
    return count


START_CHECK_TOPICS = ("/exucobot/reference", "/franka/ee_pose", "/franka/user_wrench")


def observed_topics(spec: SessionSpec) -> dict[str, type]:
    """Topic → message type of what the observer subscribes to (`SessionSpec.observed_topics`
    plus what the start check needs)."""
    if spec.observed_topics is None:
        return dict(TOPICS)
    unknown = sorted(set(spec.observed_topics) - set(TOPICS))
    if unknown:
        raise ValueError(f"observed_topics: unknown topic(s) {', '.join(unknown)}; choose from: "
                         f"{', '.join(TOPICS)}")
    wanted = set(spec.observed_topics) | set(START_CHECK_TOPICS)
    return {topic: msg_type for topic, msg_type in TOPICS.items() if topic in wanted}


def _run_session_once(spec: SessionSpec, log_dir: Path, relay: list[str] | None,
                      domain: int) -> SessionResult:
    log_dir.mkdir(parents=True, exist_ok=True)
    # a DDS domain of its own (the observer's context and the child processes read it)
    previous = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    use_project_transport()
    try:
        observer = Observer(observed_topics(spec),
                            best_effort=("/exucobot/reference", "/exucobot/mbs_state"))
        return _observe(spec, log_dir, relay, observer)
    finally:
        if previous is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = previous


class NodeExited(RuntimeError):
    """A node of the session ended while the session waited for something; the message names
    the node, its exit code, what the session waited for, and ends with the node's log."""


def _wait(observer: Observer, running: list[NodeProcess], predicate: Callable[[], bool],
          timeout_s: float, what: str) -> None:
    """Wait for `predicate`; NodeExited as soon as one of `running` ends before it holds."""
    observer.wait_for(lambda: predicate() or any(p.popen.poll() is not None for p in running),
                      timeout_s, what)
    if predicate():
        return
    node = next(p for p in running if p.popen.poll() is not None)
    raise NodeExited(f"{node.name} exited with {node.popen.returncode} while the session waited "
                     f"for {what}; its log ends:\n{node.log()[-3000:]}")


def _replay_count(replay: NodeProcess) -> int:
    """How many messages effort_replay announced it replays ("replaying N messages")."""
    match = re.search(r"replaying (\d+) messages", replay.log())
    if match is None:
        raise RuntimeError(f"effort_replay did not announce what it replays; its log ends:\n"
                           f"{replay.log()[-3000:]}")
    return int(match[1])


def _observe(spec: SessionSpec, log_dir: Path, relay: list[str] | None,
             observer: Observer) -> SessionResult:
    f = spec.push_force_n
    procs: list[NodeProcess] = []
    recorder = None
    try:
        if spec.record_to is not None:
            recorder = start_node("recorder", log_dir, "-p", f"output:={spec.record_to}",
                                  *spec.recorder_args, params_file=None)
        # Start order: the bridge first, until this observer receives its poses: it sees the
        # robot at rest before the simulation exists (with mbs_sim started first, a loaded
        # machine let mbs_sim match the bridge, calibrate and stream before this observer had
        # matched the bridge). Then mbs_sim, until this observer's subscription has matched
        # its reference publisher on the observer's own side (a publisher counts a match
        # before the subscriber has it, and what it sends in between is lost). mbs_sim streams
        # only after the bridge's start pose, a 1 s calibration and `wait_for_subscribers`
        # matched subscriptions (this observer, the bridge or its relay, the recorder), so the
        # observer sees it from sample 1.
        running = [recorder] if recorder is not None else []
        bridge = start_node(spec.bridge_executable, log_dir,
                            "-p", f"mock.push_force_n:=[{f[0]}, {f[1]}, {f[2]}]",
                            "-p", f"mock.push_start_s:={spec.push_start_s}",
                            "-p", f"mock.push_duration_s:={spec.push_duration_s}",
                            "-r", f"/exucobot/reference:={spec.reference_topic}",
                            *spec.bridge_args)
        procs.append(bridge)
        running.append(bridge)
        _wait(observer, running, lambda: len(observer.get("/franka/ee_pose")) > 0, 60.0,
              "the bridge's first pose (DDS discovery of franka_bridge)")
        sim = start_node("mbs_sim", log_dir,
                         "-p", f"wait_for_subscribers:={reference_subscribers(spec, relay)}",
                         *spec.sim_args)
        procs.insert(0, sim)
        running.append(sim)
        _wait(observer, running, lambda: observer.matched_publishers("/exucobot/reference") > 0,
              60.0, "this observer to match mbs_sim's reference publisher")
        if recorder is not None:
            rec = recorder
            _wait(observer, running, lambda: "recording /franka/" in rec.log(), 30.0,
                  "the recorder's first subscription to a /franka/ topic")
        extra = [start_node(relay[0], log_dir, *relay[1:], params_file=None)] if relay else []
        procs += extra
        running += extra
        if relay:
            _wait(observer, running,
                  lambda: observer.node.count_publishers(spec.reference_topic) > 0,
                  30.0, f"DDS discovery of {relay[0]}")
        for executable, args in spec.extra_nodes:
            node = start_node(executable, log_dir, *args, params_file=None)
            procs.insert(0, node)  # stopped first, while the simulation still streams
            extra.append(node)
            running.append(node)
        # stop order: the extra nodes, mbs_sim (procs[len(extra_nodes)]), the replay, the
        # bridge, which then ramps down on the stall, the relay
        replay = None
        if spec.replay_file is not None:
            # it plays only once the bridge, this observer and the recorder have matched its
            # publisher: a bridge matching late misses the start of the push
            listeners = 2 + (recorder is not None)
            replay = start_node("effort_replay", log_dir, "-p", f"input:={spec.replay_file}",
                                "-p", "start_after_topic:=/exucobot/reference",
                                "-p", f"delay_s:={spec.replay_delay_s}",
                                "-p", f"wait_for_subscribers:={listeners}",
                                "-p", "exit_when_done:=false", *spec.replay_args,
                                params_file=None)
            procs.insert(len(spec.extra_nodes) + 1, replay)
            running.append(replay)
            _wait(observer, running,
                  lambda: observer.matched_publishers("/franka/user_wrench") > 0, 60.0,
                  "this observer to match effort_replay's wrench publisher")
        result = SessionResult(observer, bridge, sim, extra, recorder, replay)
        _wait(observer, running, lambda: len(observer.get("/exucobot/reference")) > 0, 60.0,
              "the first reference sample from mbs_sim")
        end_s = observer.get("/exucobot/reference")[0].stamp_s + spec.duration_s
        if spec.observed_topics is not None:
            # the start check has its first sample and pose: stop taking the streams it alone
            # needed, so this process no longer costs mbs_sim and the bridge a subscriber
            for topic in ("/exucobot/reference", "/franka/ee_pose"):
                if topic not in spec.observed_topics:
                    observer.unsubscribe(topic)
        if replay is not None:
            # the replay starts on its trigger, its delay and its subscribers' matching: the
            # session runs as long after the replay's start as it was meant to
            _wait(observer, running, lambda: len(observer.get("/franka/user_wrench")) > 0, 60.0,
                  "the first replayed wrench from effort_replay")
            running.remove(replay)  # with exit_when_done it ends once it has played
            end_s = max(end_s, observer.get("/franka/user_wrench")[0].stamp_s
                        + spec.duration_s - spec.replay_delay_s)
            # and at least until this observer has every wrench the replay announced: how
            # long a loaded machine takes to deliver them is not the session's to cut short
            total = _replay_count(replay)
            _wait(observer, running,
                  lambda: len(observer.get("/franka/user_wrench")) >= total, 90.0,
                  f"all {total} replayed wrenches at this observer")
        _wait(observer, running, lambda: time.time() > end_s, spec.duration_s + 90.0,
              f"{spec.duration_s} s of the session")
    finally:
        for proc in procs:
            proc.stop()
        if recorder is not None:
            recorder.stop(timeout_s=30.0)  # last: it records the ramp-down and the stop
        observer.close()
    return result


def session_data(result: SessionResult) -> SessionData:
    """What the observer received, as the report's SessionData (receipt = the observer's)."""
    rows = {topic: [(int(r.stamp_s * 1e9), r.msg) for r in result.observer.get(topic)]
            for topic in (REFERENCE, EE_POSE, WRENCH, STATUS)}
    return from_messages(rows, "observer")


def summarise(result: SessionResult, axis: int = 0) -> dict[str, float]:
    """Metrics of a session (report/metrics.py); times in ms, lengths in mm, forces in N."""
    return session_metrics(session_data(result), axis)
