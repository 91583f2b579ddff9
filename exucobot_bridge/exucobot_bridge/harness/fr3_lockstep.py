"""The real fr3 backend on franky-sim in lockstep: robot time advances 1 ms per command, whatever
the load.

`fr3_lockstep(log_path)` starts franky-sim in lockstep mode (franky_sim_server.py: the simulator
steps once per motion command it receives), connects the real `Fr3Backend` (pylibfranka, the
libfranka protocol, MuJoCo's dynamics — nothing faked), starts its motion and waits until the
command/state exchange is in lockstep. It yields an `Fr3Lockstep`: the started backend and the
clock a `ControlLoop` needs to run on robot time::

    with fr3_lockstep(tmp_path / "franky-sim.log") as run:
        loop = ControlLoop(LoopConfig(backend="fr3", realtime=False), run.backend, channels,
                           wall_ns=run.clock, monotonic_ns=run.clock, sleep=run.clock.sleep)
        while ...:
            # push the ReferenceSamples due by loop.state.time_ns into channels.ring
            loop.tick()

Afterwards the motion is ended (`finish()`: a stop ramp within the limits, then
motion_finished) unless the loop already ended it, and the simulator is stopped.

Why a warm-up: libfranka's `startMotion` waits for a state showing the motion and its first
`readOnce` for one more, so franky-sim steps on 1 ms deadlines until the first command arrives;
states of that window may still wait unread when the first commands come. `synchronise` sends
zero twists (the robot stays at rest) until the robot reports a command step
(`control_command_success_rate` > 0 in lockstep mode); from then on each `step` is one 1 ms
tick of robot time.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from exucobot_bridge.harness.franky_sim_server import FrankySim, next_loopback_address
from exucobot_bridge.robot.backend import RobotConnectionError, RobotError, RobotState
from exucobot_bridge.robot.fr3_backend import Fr3Backend
from exucobot_bridge.robot.franka_config import FrankaConfig
from exucobot_bridge.trajectory.limit_profiles import FR3, LimitProfile

# zero-twist commands the warm-up may take before the exchange is in lockstep (it takes 1-3)
SYNC_COMMANDS = 50


class RobotClock:
    """The control loop's wall and monotonic clock in lockstep: the robot time of `backend`'s
    last state, ns. `sleep` does nothing (robot time advances only by ticking)."""

    def __init__(self, backend: Fr3Backend) -> None:
        self._backend = backend

    def __call__(self) -> int:
        return self._backend.state.time_ns

    def sleep(self, _seconds: float) -> None:
        """The loop's sleep in lockstep: nothing to wait for."""


@dataclass(frozen=True)
class Fr3Lockstep:
    """A started fr3 backend on a lockstep franky-sim.

    backend: the real `Fr3Backend`, its Cartesian velocity motion started and in lockstep.
    clock: the robot clock for `ControlLoop(wall_ns=, monotonic_ns=, sleep=clock.sleep)`.
    sim: the simulator process (its log holds franky-sim's motion responses).
    start_state: the backend's state when the warm-up ended (the robot at rest).
    """

    backend: Fr3Backend
    clock: RobotClock
    sim: FrankySim
    start_state: RobotState


def synchronise(backend: Fr3Backend, max_commands: int = SYNC_COMMANDS) -> RobotState:
    """Send zero twists until the robot reports a step that carried a command (lockstep mode:
    `control_command_success_rate` > 0); returns that state. RobotConnectionError when the
    simulator does not enter lockstep within `max_commands` (not in lockstep mode?)."""
    state = backend.state
    for _ in range(max_commands):
        state = backend.step(np.zeros(6))
        if state.control_command_success_rate > 0.0:
            return state
    raise RobotConnectionError(
        f"franky-sim at {backend.config.robot_ip} did not step on a command within "
        f"{max_commands} commands: is it running in lockstep mode (--lockstep)?")


@contextlib.contextmanager
def fr3_lockstep(log_path: Path | None = None, *, franka: FrankaConfig | None = None,
                 limits: LimitProfile = FR3, sim: FrankySim | None = None,
                 start_timeout_s: float = 90.0) -> Iterator[Fr3Lockstep]:
    """franky-sim in lockstep mode (its log at `log_path`) and a started `Fr3Backend` on it.

    franka: the backend's config; its robot_ip is replaced by the simulator's address and
    realtime_config by 'ignore' (None: the defaults). limits: the profile the backend's stop
    ramp keeps to. sim: instead of a simulator of its own, a running lockstep one to connect to
    (it keeps running afterwards, and the robot starts where the last client left it).
    Raises RobotConnectionError when the simulator does not start, is not in lockstep mode or
    does not enter lockstep; ValueError without `log_path` or `sim`.
    """
    with contextlib.ExitStack() as stack:
        if sim is None:
            if log_path is None:
                raise ValueError("fr3_lockstep needs log_path (for a simulator of its own) "
                                 "or sim (a running lockstep simulator)")
            sim = stack.enter_context(FrankySim(next_loopback_address(), log_path,
                                                start_timeout_s=start_timeout_s, lockstep=True))
        elif not sim.lockstep or not sim.alive:
            raise RobotConnectionError(f"franky-sim at {sim.address} is not running in "
                                       "lockstep mode (FrankySim(lockstep=True))")
        config = replace(franka if franka is not None else FrankaConfig(),
                         robot_ip=sim.address, realtime_config="ignore")
        backend = Fr3Backend(config, limits)
        try:
            backend.start()
            start = synchronise(backend)
            yield Fr3Lockstep(backend, RobotClock(backend), sim, start)
        finally:
            with contextlib.suppress(RobotError):  # the motion already ended with the error
                backend.finish()
            backend.close()
