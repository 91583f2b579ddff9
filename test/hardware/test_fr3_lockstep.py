"""harness/fr3_lockstep.py and franky_sim_server.py's lockstep mode: the real Fr3Backend
(pylibfranka) against franky-sim stepped once per command."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from exucobot_bridge.harness.fr3_lockstep import fr3_lockstep
from exucobot_bridge.harness.franky_sim_server import (
    FrankySim,
    lockstep_counts,
    next_loopback_address,
)
from exucobot_bridge.robot.backend import RobotConnectionError, RobotError

COMMANDS = 600
STALL_EVERY = 100   # commands
STALL_S = 0.05      # wall-clock s; on 1 ms deadlines the robot clock would run on 50 ms


def play_commands(sim: FrankySim, stall: bool) -> tuple[np.ndarray, np.ndarray]:
    """COMMANDS twists (a half sine along +y, 50 mm/s peak) on a fresh lockstep `sim` → robot
    times (ns) of the states, the final joint positions. `stall`: the client sleeps STALL_S of
    wall time every STALL_EVERY commands."""
    with fr3_lockstep(sim=sim) as run:
        times = []
        twist = np.zeros(6)
        for k in range(COMMANDS):
            twist[1] = 0.05 * np.sin(np.pi * k / COMMANDS)
            times.append(run.backend.step(twist).time_ns)
            if stall and k % STALL_EVERY == 0:
                time.sleep(STALL_S)
        q = run.backend.state.q_rad.copy()
        assert run.backend.state.control_command_success_rate == 1.0
    return np.array(times), q


def test_each_command_advances_robot_time_by_one_ms_and_a_stalling_client_changes_nothing(
        tmp_path: Path) -> None:
    sims = [FrankySim(next_loopback_address(), tmp_path / f"{name}.log", lockstep=True)
            for name in ("calm", "stalled")]
    try:
        with ThreadPoolExecutor(len(sims)) as pool:  # both start at once: MuJoCo's load is slow
            list(pool.map(FrankySim.start, sims))
        calm_times, calm_q = play_commands(sims[0], stall=False)
        stalled_times, stalled_q = play_commands(sims[1], stall=True)
    finally:
        for sim in sims:
            sim.stop()
    calm_log, stalled_log = (sim.log() for sim in sims)
    for times in (calm_times, stalled_times):
        assert np.all(np.diff(times) == 1_000_000), np.unique(np.diff(times))
    # the same commands from the same start: bit-identical joints, however the client was late
    assert np.array_equal(calm_q, stalled_q), np.abs(calm_q - stalled_q).max()
    for log in (calm_log, stalled_log):
        counts = lockstep_counts(log)
        assert counts is not None, log[-2000:]
        # every command stepped once: the warm-up's, the played ones, motion_finished
        assert counts["command_steps"] >= COMMANDS + 1, counts


def test_a_realtime_simulator_is_refused_for_lockstep_and_named(tmp_path: Path) -> None:
    sim = FrankySim(next_loopback_address(), tmp_path / "franky-sim.log")
    with (pytest.raises(RobotConnectionError,
                        match=rf"franky-sim at {sim.address} is not running in lockstep mode"),
          fr3_lockstep(sim=sim)):
        pass


def test_without_a_log_path_or_a_simulator_it_refuses_to_start() -> None:
    with pytest.raises(ValueError, match=r"needs log_path .* or sim"), fr3_lockstep():
        pass


def test_a_simulator_stops_when_the_process_that_started_it_is_killed(tmp_path: Path) -> None:
    """A killed test process (no context exit) leaves no simulator behind on the CPU."""
    import signal
    import subprocess
    import sys
    log = tmp_path / "orphan.log"
    starter = subprocess.run(
        [sys.executable, "-c",
         "import sys\n"
         "from pathlib import Path\n"
         "from exucobot_bridge.harness.franky_sim_server import FrankySim, "
         "next_loopback_address\n"
         f"sim = FrankySim(next_loopback_address(), Path({str(log)!r}), lockstep=True).start()\n"
         "print(sim.popen.pid, flush=True)\n"
         "import os, signal; os.kill(os.getpid(), signal.SIGKILL)\n"],
        capture_output=True, text=True, timeout=120)
    assert starter.returncode == -signal.SIGKILL, starter.stderr
    pid = int(starter.stdout.split()[-1])
    deadline = time.monotonic() + 30.0
    while Path(f"/proc/{pid}").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    alive = Path(f"/proc/{pid}").exists() and "zombie" not in Path(
        f"/proc/{pid}/status").read_text().lower()
    assert not alive, f"franky-sim {pid} still runs:\n{log.read_text()}"
    assert "the process that started it ended; stopping" in log.read_text()


def test_a_simulator_gone_mid_motion_is_a_robot_error_named_on_every_later_step(
        tmp_path: Path) -> None:
    """The connection ends with the motion: the step that meets it raises the robot error, and
    every later step (read-only after an error) raises it again by the same name -- not
    libfranka's bare "Net Exception", which the control loop would not catch as a robot
    error."""
    sim = FrankySim(next_loopback_address(), tmp_path / "gone.log", lockstep=True)
    with sim, fr3_lockstep(sim=sim) as run:
        twist = np.zeros(6)
        for _ in range(50):
            run.backend.step(twist)
        sim.stop()
        with pytest.raises(RobotError) as first:
            for _ in range(5000):  # libfranka notices within its receive timeout
                run.backend.step(twist)
        with pytest.raises(RobotError) as later:
            run.backend.step(twist)
    assert later.value.error_name == first.value.error_name, (first.value, later.value)
