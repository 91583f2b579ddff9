"""vr_sync as a real process next to mbs_sim and the mock Panda over Fast DDS (loopback): it
mirrors the stream, places the model from the pose topic or from FK of the joint states, refuses
the states of another model naming both models, shows stale when the simulation dies and
recovers when it comes back. Only contracts are judged (order, placement, names, stale and
recovery); at which rate states are applied is a matter of the machine's load, and which state
each frame shows is asserted in simulated time (vr_scene/test_frames_behind_in_simulated_time.py).
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from vr_support.processes import (
    placement_vr_m,
    private_dir,
    read_frames,
    thesis_lab_config,
    wait_for_log,
    with_logs_of,
)

from exucobot_bridge.harness.dds_domain import fresh_domain
from exucobot_bridge.harness.processes import NodeProcess, Observer, start_node
from exucobot_bridge.harness.xvfb import xvfb_display

pytestmark = pytest.mark.dds

START_S = 300.0
"""How long a process may take to start or to connect: a wait, not a verdict (five processes
importing Exudyn, Pinocchio and rclpy at once take minutes when two cores are shared)."""
EVENT_S = 60.0
"""How long vr_sync may take to notice an event (a dead writer, a refused state)."""


@dataclass
class Session:
    main: NodeProcess
    fk: NodeProcess
    bad: NodeProcess
    dirs: dict[str, Path]
    sim_restarted: bool
    robot: NodeProcess | None = None
    params: NodeProcess | None = None
    killed_ns: int = 0
    """Wall clock (time.time_ns) when the first simulation was SIGKILLed."""
    killed_at: int = 0
    """Length of the main mirror's log when the first simulation was SIGKILLed."""


def _start_vr(name: str, log_dir: Path, *args: str, display: str | None = None,
              params_file: Path | None = None) -> NodeProcess:
    log_dir.mkdir(parents=True, exist_ok=True)
    previous = os.environ.get("DISPLAY")
    if display:
        os.environ["DISPLAY"] = display
    try:
        return start_node("vr_sync", log_dir, "-r", f"__node:={name}",
                          "-p", f"frame_log:={log_dir / 'frames.json'}", *args,
                          params_file=params_file)
    finally:
        if display and previous is None:
            os.environ.pop("DISPLAY", None)
        elif display:
            os.environ["DISPLAY"] = previous  # type: ignore[assignment]


@pytest.fixture(scope="module")
def session() -> Iterator[Session]:
    with private_dir("vr_sync") as root:
        yield from _session(root)


def _session(root: Path) -> Iterator[Session]:
    dirs = {k: root / k for k in ("robot", "sim1", "sim2", "main", "fk", "bad", "params")}
    for d in dirs.values():
        d.mkdir()
    previous = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(fresh_domain())
    procs: list[NodeProcess] = []
    observer = Observer({"/franka/ee_pose": PoseStamped})
    try:
        with xvfb_display() as display:
            try:
                robot = start_node("mock_panda", dirs["robot"])
                procs.append(robot)
                observer.wait_for(lambda: len(observer.get("/franka/ee_pose")) > 0, START_S,
                                  "the mock Panda's first pose")
                main = _start_vr("vr_sync", dirs["main"], display=display,
                                 params_file=thesis_lab_config())
                fk = _start_vr("vr_sync_fk", dirs["fk"], "-p", "ee_source:=joint_states",
                               "-p", "render:=false", "-p", "devices.source:=static",
                               "-p", "devices.static_serials:=[LHR-CTRL, LHR-HAND]",
                               "-p", "devices.static_poses:=[1.0, 1.0, 0.3, 0.0, 0.0, 0.0, 1.0, "
                                     "1.9, 1.2, -0.1, 0.0, 0.0, 0.0, 1.0]",
                               "-p", "devices.hand_tracker_serial:=LHR-HAND")
                bad = _start_vr("vr_sync_bad", dirs["bad"], "-p", "model:=mass_spring_damper",
                                "-p", "render:=false")
                # the same model with other parameters: the same sizes, only the signature differs
                params = _start_vr("vr_sync_params", dirs["params"],
                                   "-p", "model_params:=[length_m=0.7]", "-p", "render:=false")
                procs += [main, fk, bad, params]
                for p in (main, fk, bad, params):
                    wait_for_log(p, "mirroring model", START_S)
                sim = start_node("mbs_sim", dirs["sim1"])
                procs.append(sim)
                wait_for_log(main, "placed the model", START_S, needs=[sim, robot])
                wait_for_log(fk, "placed the model", EVENT_S)
                wait_for_log(bad, "model mismatch: mbs_sim", EVENT_S)
                wait_for_log(params, "model mismatch: the simulation's states come from", EVENT_S)
                time.sleep(1.0)  # mirror for a while
                # the simulation dies (no clean shutdown): lease expiry and the stale view
                # each event is looked for past the one before it: a starved mirror can turn stale
                # and live again within the first run, and DDS reports the dead writer's lease
                # expiry and the new writer independently (the expiry came after the new stream
                # once); the view is stale after the kill, so the next "live" is the second run's
                killed_at = len(main.log())
                killed_ns = time.time_ns()
                sim.popen.send_signal(signal.SIGKILL)
                sim.popen.wait(10)
                stale_at = wait_for_log(main, "stale: no MbsState for", EVENT_S, after=killed_at)
                sim2 = start_node("mbs_sim", dirs["sim2"])
                procs.append(sim2)
                wait_for_log(main, "MbsState stream live", START_S, after=stale_at,
                             needs=[sim2, robot])
                # the bridge follows the second run's references (issue 13: a new stream)
                wait_for_log(robot, "new reference stream", EVENT_S, needs=[sim2])
                time.sleep(1.0)  # some frames after the recovery
                for p in (main, fk, bad, params):
                    assert p.stop(timeout_s=EVENT_S) == 0, p.log()[-3000:]
                session = Session(main, fk, bad, dirs, sim_restarted=True, robot=robot,
                                  params=params, killed_ns=killed_ns, killed_at=killed_at)
            finally:  # before Xvfb goes: a renderer that loses its display aborts
                for p in reversed(procs):
                    p.stop()
    except AssertionError as exc:
        raise AssertionError(with_logs_of(exc, procs)) from None
    finally:
        observer.close()
        if previous is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = previous
    yield session


def test_vr_sync_applies_the_stream_in_step_order(session: Session) -> None:
    """Within each simulation run the applied steps rise; every received state is applied or
    counted as out of order (applied on arrival: each accepted state is applied once, and
    logged). The restart is told by the run's stream id (MbsState.stream), whatever step the
    second run had reached when the mirror saw it first: counted once, logged once."""
    frames, payload = read_frames(session.dirs["main"] / "frames.json")
    counters = payload["counters"]
    assert counters["mismatched"] == 0 and counters["incompatible_qos"] == 0, counters
    assert counters["received"] == counters["accepted"] + counters["out_of_order"] \
        + counters["other_stream"], counters
    assert counters["accepted"] == counters["applied"] == len(frames), counters
    assert np.all(frames[:, 0] >= frames[:, 2]), "a state is rendered after it was received"
    first_run = frames[frames[:, 1] < session.killed_ns]
    second_run = frames[frames[:, 1] >= session.killed_ns]
    assert len(first_run) and len(second_run), "states of both simulation runs are applied"
    for run in (first_run, second_run):
        assert np.all(np.diff(run[:, 3]) > 0), "steps must rise within a simulation run"
    assert counters["restarts"] == 1 and counters["other_stream"] == 0, counters
    assert session.main.log().count("the simulation restarted; mirroring it") == 1
    print(f"states applied at {1e9 / np.median(np.diff(frames[:, 0])):.1f} Hz (median), "
          f"published at 60 Hz; {counters['out_of_order']} out of order, "
          f"{counters['frames']} frames drawn, {counters['missed_frames']} due ones missed")


def test_model_is_placed_at_the_end_effector_from_pose_and_from_fk_alike(
        session: Session) -> None:
    from_pose = placement_vr_m(session.main.log())
    from_fk = placement_vr_m(session.fk.log())
    assert np.linalg.norm(from_pose - from_fk) < 0.005, (from_pose, from_fk)
    # robot base [2.24436, 0.538307, -0.103172] + remapped knob (~[0.31, 0, 0.53]) + 0.5 m rod
    assert np.allclose(from_pose, [2.24436 - 0.307, 0.538307 + 0.53 + 0.5, -0.103172], atol=0.03)


def test_states_of_another_model_are_refused_naming_sizes_and_both_models(
        session: Session) -> None:
    log = session.bad.log()
    assert "refusing to apply it: ode2 7 received vs" in log, log[-3000:]
    assert "vr_sync built model 'mass_spring_damper'" in log
    assert "mbs_sim (/mbs_sim) loaded model 'pendulum'" in log
    _, payload = read_frames(session.dirs["bad"] / "frames.json")
    assert payload["counters"]["applied"] == 0 and payload["counters"]["mismatched"] > 0


def test_states_of_the_same_model_with_other_parameters_are_refused_naming_both(
        session: Session) -> None:
    assert session.params is not None
    log = session.params.log()
    assert ("model mismatch: the simulation's states come from 'pendulum', vr_sync loaded "
            "'pendulum length_m=0.7'; state refused") in log, log[-3000:]
    assert "placed the model" not in log  # nothing of the other model was shown


def test_dead_simulation_is_noticed_shown_stale_and_the_mirror_recovers(
        session: Session) -> None:
    frames, payload = read_frames(session.dirs["main"] / "frames.json")
    c = payload["counters"]
    assert c["liveliness_lost"] >= 1 and c["deadline_missed"] >= 1, c
    assert c["stale_episodes"] >= 1 and payload["stale_frames"] > 0, c
    gap_s = np.max(np.diff(frames[:, 0])) * 1e-9
    assert gap_s > 1.0, "the simulation was dead for longer than the lease"
    after = frames[np.argmax(np.diff(frames[:, 0])) + 1:]
    assert len(after) > 0, "the mirror applies states again after the restart"
    log = session.main.log()
    # the dead writer's lease expiry and the new writer's first states are separate DDS
    # events: under load the liveliness report came after the new stream (seen); what holds
    # is that both happen, and the view turns live again after it turned stale. Which of the
    # two comes last in the log is not: a mirror starved under load turns stale and live again
    # after the recovery too (seen under a 1.2-core quota)
    assert "lost liveliness" in log
    stale = log.index("stale: no MbsState for", session.killed_at)
    assert log.find("MbsState stream live", stale) > stale, log[session.killed_at:][-3000:]


def test_the_bridge_follows_the_restarted_simulation_as_a_new_stream(session: Session) -> None:
    """The second mbs_sim's references (sequence from 1 again) are a new stream to the bridge:
    logged once, the robot re-synchronised, no sample of it refused as a second simulation."""
    assert session.robot is not None
    log = session.robot.log()
    assert log.count("new reference stream") == 1, log[-3000:]
    assert "has been quiet for" in log and "re-synchronises to it" in log
    assert "a second reference stream" not in log
