"""A callback-driven backend (panda: libfranka calls the loop every millisecond from inside
`run_motion`) driven tick by tick by the simulated-time harness, deterministically.

The harness owns the time: it delivers samples, steps mbs_sim, then wants exactly one robot
tick. A callback-driven backend owns the loop instead (`ControlLoop.run` → `run_motion` →
`on_robot_tick` per tick). `CallbackLockstep` runs `ControlLoop.run` on a worker thread and
gates every robot tick the loop serves — `on_robot_tick` in a motion, `backend.read` between
motions — behind a strict hand-off: `tick()` lets exactly one through and waits until it is
served. Only one of the two threads ever runs, so a run is as deterministic as with a stepped
backend (`harness/system_sim.run(..., rig=CallbackLockstep(...))`); the real `PandaBackend`,
its callback path and `ControlLoop.on_robot_tick` are what run. An exception on the worker is
raised out of the next `tick()`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from exucobot_bridge.errors import ExucobotBridgeError
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.robot.backend import CallbackRobotBackend, MotionCommand, RobotState

# robot ticks `finish` grants the stop ramp before it calls the loop stuck (a ramp from the
# envelope's top speed takes a few hundred)
FINISH_TICKS = 5000
# wall seconds a hand-off may take: only a deadlocked worker takes longer
HANDOFF_TIMEOUT_S = 60.0


class LockstepError(ExucobotBridgeError):
    """The worker thread did not hand back a tick (deadlock) or the loop did not finish."""


class CallbackLockstep:
    """The rig of a callback-driven backend. `attach(loop)` once the loop is built on
    `backend` and `clock`; then `tick()` per robot millisecond; `finish()` at the end."""

    def __init__(self, backend: CallbackRobotBackend) -> None:
        self._backend = backend
        self._go = threading.Semaphore(0)
        self._done = threading.Semaphore(0)
        self._parked = threading.Event()  # the worker waits at a gate
        self._thread: threading.Thread | None = None
        self._loop: ControlLoop | None = None
        self._failure: BaseException | None = None
        self._ended = False
        self.ticks = 0

    @property
    def backend(self) -> CallbackRobotBackend:
        return self._backend

    @property
    def clock(self) -> Callable[[], int]:
        """The loop's wall and monotonic clock: the robot time of the last state, ns."""
        return lambda: self._backend.state.time_ns

    def attach(self, loop: ControlLoop) -> None:
        """Gate the loop's robot ticks and start `loop.run()` on the worker (it waits for
        the first `tick()`)."""
        if self._thread is not None:
            raise LockstepError("CallbackLockstep.attach: already attached to a loop")
        serve = loop.on_robot_tick
        read = self._backend.read

        def gated_tick(state: RobotState) -> MotionCommand:
            self._wait_for_go()
            try:
                return serve(state)
            finally:
                self._done.release()

        def gated_read() -> RobotState:
            self._wait_for_go()
            try:
                return read()
            finally:
                self._done.release()

        loop.on_robot_tick = gated_tick  # type: ignore[method-assign]
        self._backend.read = gated_read  # type: ignore[method-assign]
        self._loop = loop
        self._thread = threading.Thread(target=self._run, args=(loop,), name="callback-lockstep",
                                        daemon=True)
        self._thread.start()
        # nothing of the loop runs beside the harness: wait until the worker is at its first
        # gate (or has ended: a motion that could not start)
        while not self._parked.wait(0.01):
            if self._ended:
                self._raise_failure()
                return

    def tick(self) -> None:
        """One robot tick: let the worker serve it and wait until it has."""
        if self._ended:
            self._raise_failure()
            return  # the loop ended its motion for good: robot time stands still
        self._go.release()
        if not self._done.acquire(timeout=HANDOFF_TIMEOUT_S):
            raise LockstepError(f"the control loop did not serve a robot tick within "
                                f"{HANDOFF_TIMEOUT_S} s (tick {self.ticks})")
        self.ticks += 1
        self._raise_failure()

    def finish(self) -> None:
        """Ask the loop to stop (a ramp to rest, then motion_finished) and tick until its
        `run` returned."""
        loop = self._loop
        if loop is None or self._thread is None:
            return
        loop.request_stop()
        for _ in range(FINISH_TICKS):
            if self._ended:
                break
            self.tick()
        self._thread.join(HANDOFF_TIMEOUT_S)
        self._raise_failure()
        if not self._ended:
            raise LockstepError(f"the control loop did not finish within {FINISH_TICKS} robot "
                                "ticks after a stop request")

    def _wait_for_go(self) -> None:
        self._parked.set()
        self._go.acquire()

    def _run(self, loop: ControlLoop) -> None:
        try:
            loop.run()
        except BaseException as exc:  # handed to the harness thread by the next tick
            self._failure = exc
        finally:
            self._ended = True
            self._done.release()  # the tick that was let through ended the run

    def _raise_failure(self) -> None:
        failure: Any = self._failure
        if failure is not None:
            self._failure = None
            raise failure
