"""A defect in the trajectory core, in robot time: the loop ends the motion (the backend's
finish ramps the command to rest), publishes the fault by name and never raises, even when
the robot refuses that stop itself."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.backend import RobotError, RobotState
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerConfig


class RefusedStop(MockPanda):
    """A mock Panda whose stop at the end of the motion breaks a joint limit (as a Cartesian
    ramp to rest near a joint's limits can): the robot ends it with its reflex."""

    def finish(self) -> RobotState:
        name = "cartesian_motion_generator_joint_velocity_discontinuity"
        state = replace(super().finish(), robot_mode="reflex", error=name)
        raise RobotError(name, "joint 2: 7.6 (1.01x limit)", state)


@pytest.mark.parametrize("backend", [MockPanda, RefusedStop], ids=["stop", "refused-stop"])
def test_a_core_that_raises_ends_the_motion_names_the_fault_and_the_loop_never_raises(
        backend: type[MockPanda], monkeypatch: pytest.MonkeyPatch) -> None:
    config = LoopConfig(backend="mock", realtime=False, streamer=StreamerConfig(target_fill=4),
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, backend(config.mock), channels)
    p0 = loop.state.position_base_m.copy()
    for tick in range(400):  # moving along y at up to 0.1 m/s
        if tick % 5 == 0:
            t = (tick + 5) * 1e-3
            channels.ring.push(ReferenceSample.from_arrays(
                tick // 5 + 1, t, 0.005, 0, p0 + np.array([0.0, 0.05 * t * t, 0.0]),
                [0.0, 0.1 * t, 0.0]))
        loop.tick()
    assert np.linalg.norm(loop.state.dq_rad_s) > 0.01  # moving when the core fails

    def defect(*_args: object) -> None:
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(loop.streamer, "tick", defect)
    loop.tick()  # never raises
    text = channels.read_text()["last_error"]
    assert text.startswith("internal_fault: ZeroDivisionError: float division by zero"), text
    assert loop.finished  # the motion is over, the loop ends
    assert loop.state.robot_mode == ("reflex" if backend is RefusedStop else "idle")
    if backend is RefusedStop:
        assert "the stop then ended in cartesian_motion_generator_joint_velocity" in text, text
