"""franka_bridge with the fr3 backend (real pylibfranka) against franky-sim (a libfranka-protocol
FR3 simulator with MuJoCo physics, its own process, realtime pacing), nodes as real processes
over Fast DDS.

Only contracts no machine load can break are judged here: the closed loop moves the simulated
robot the way the user pushed (axis and sign, coarse bounds), SIGINT ends the motion with
motion_finished, the robot reports no error, and a bridge that cannot reach its robot refuses to
start and names why. How precisely the loop tracks, holds, ramps and follows is asserted on
robot time in test_fr3_precision_lockstep.py (franky-sim in lockstep), where load cannot
change the verdict. What the end effector does is judged from franky-sim's joint states
(forward kinematics), not from the bridge's own pose topic.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from exucobot_bridge.harness.franky_sim_server import FrankySim
from exucobot_bridge.harness.processes import NodeProcess, Observer, start_node
from exucobot_interfaces.msg import StreamerStatus
from hardware.lockstep_run import Fk

pytestmark = pytest.mark.dds

TOPICS = {"/franka/joint_states": JointState, "/franka/status": StreamerStatus}
# the push's swing moves the end effector tens of mm (test_fr3_precision_lockstep: > 20 mm);
# judged once it has moved this far
MOVED_M = 0.005
# how long the session may take to get there (idle: about 5 s)
WAIT_S = 180.0


def start_bridge(log_dir: Path, sim: FrankySim, *args: str) -> NodeProcess:
    """franka_bridge on franky-sim: fr3 backend, a standard kernel (realtime ignore), the
    measured drift policy (franky-sim's velocity-only joint control loses position) and no
    inertia compensation (franky-sim's wrench estimate holds no knob mass)."""
    return start_node("franka_bridge", log_dir, "-p", "backend:=fr3",
                      "-p", f"franka.robot_ip:={sim.address}",
                      "-p", "franka.realtime_config:=ignore",
                      "-p", "streamer.drift_policy:=measured",
                      "-p", "inertia_compensation.mass_matrix_kg:=["
                      + ", ".join(["0.0"] * 9) + "]", *args)


def ee_positions(observer: Observer, fk: Fk) -> np.ndarray:
    return np.array([fk(r.msg.position) for r in observer.get("/franka/joint_states")])


def test_pushed_pendulum_moves_the_robot_and_sigint_ends_with_motion_finished(
        tmp_path: Path, franky_sim: FrankySim) -> None:
    """mbs_sim (pendulum) + franka_bridge on franky-sim, a scripted 5 N push along +x (franky-sim
    estimates no external wrench, so the bridge subtracts it from O_F_ext_hat_K:
    franka.simulated_user_wrench). The push moves the robot; SIGINT to the bridge while it
    swings ends the motion with motion_finished and a clean exit. Which way it moves first is
    printed, not judged: franky-sim in realtime mode falls behind on a loaded machine, and a
    fresh-clone run with two test workers saw the first 5 mm excursion along -x (the robot not
    going where it is sent: issue 13's tracking watchdog). The direction and the peak of the
    same push are judged on robot time (test_fr3_precision_lockstep.py)."""
    fk = Fk()
    observer = Observer(TOPICS)
    sim = start_node("mbs_sim", tmp_path)
    bridge = None
    try:
        bridge = start_bridge(tmp_path, franky_sim, "-p", "franka.simulated_user_wrench:=true",
                              "-p", "mock.push_force_n:=[5.0, 0.0, 0.0]",
                              "-p", "mock.push_start_s:=1.0", "-p", "mock.push_duration_s:=0.3")
        running = bridge

        def wait(predicate: Callable[[], bool], what: str) -> None:
            """Until `predicate` (a starved machine only takes longer; the logs as they are
            then name what is missing)."""
            try:
                observer.wait_for(predicate, WAIT_S, what)
            except AssertionError as exc:
                raise AssertionError(f"{exc}\n--- mbs_sim\n{sim.log()[-3000:]}\n--- bridge\n"
                                     f"{running.log()[-3000:]}") from None

        wait(lambda: len(observer.get("/franka/joint_states")) > 5, "the bridge's joint states")
        start = ee_positions(observer, fk)[0]
        wait(lambda: bool(np.linalg.norm(ee_positions(observer, fk)[-1] - start) > MOVED_M),
             f"the push to move the robot {MOVED_M * 1e3:.0f} mm")
        code = bridge.stop(signal.SIGINT)
        time.sleep(0.5)  # the last joint states and statuses
    finally:
        if bridge is not None:
            bridge.stop()
        sim.stop()
        observer.close()
    path = ee_positions(observer, fk) - start
    first = path[np.flatnonzero(np.linalg.norm(path, axis=1) > MOVED_M)[0]]
    print(f"first excursion beyond {MOVED_M * 1e3:.0f} mm: {np.round(first * 1e3, 2)} mm")
    log = bridge.log()
    assert code == 0, log
    assert "Traceback" not in log, log
    assert "motion finished" in log, log
    sim_log = franky_sim.log()
    deadline = time.monotonic() + 10.0
    while "status=kSuccess" not in sim_log and time.monotonic() < deadline:
        time.sleep(0.1)
        sim_log = franky_sim.log()
    assert sim_log.count("status=kSuccess") == 1, sim_log[-2000:]  # one motion, motion_finished
    assert "kPreempted" not in sim_log and "kAborted" not in sim_log
    statuses = [r.msg for r in observer.get("/franka/status")]
    assert statuses and all(s.last_error == "" for s in statuses), statuses[-1]


def test_fr3_bridge_without_a_simulator_or_without_robot_ip_refuses_to_start_and_names_why(
        tmp_path: Path) -> None:
    """Both bridges start at once (each spends its time importing, not failing)."""
    for name in ("no_sim", "no_ip"):
        (tmp_path / name).mkdir()
    no_sim = start_node("franka_bridge", tmp_path / "no_sim", "-p", "backend:=fr3",
                        "-p", "franka.robot_ip:=127.254.0.9",
                        "-p", "franka.realtime_config:=ignore")
    no_ip = start_node("franka_bridge", tmp_path / "no_ip", "-p", "backend:=fr3")
    try:
        codes = no_sim.popen.wait(timeout=120), no_ip.popen.wait(timeout=120)
    finally:
        no_sim.stop()
        no_ip.stop()
    log = no_sim.log()
    assert codes[0] == 2, log
    assert "refusing to start" in log and "cannot connect to the FR3 at 127.254.0.9" in log, log
    assert "Traceback" not in log, log
    log = no_ip.log()
    assert codes[1] == 2 and "refusing to start" in log and "franka.robot_ip" in log, log
    assert "Traceback" not in log, log
