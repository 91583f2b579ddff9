"""The panda backend in the simulated-time system harness: the real `PandaBackend` and the
callback-driven `ControlLoop.run` (libfranka 0.9's contract, reproduced by panda_fake.py over
the MockPanda), served one robot tick per harness tick by `CallbackLockstep`
(harness/callback_lockstep.py), against the real model, mbs_sim's core and the transport
models. The push is injected into the published wrench (`franka.simulated_user_wrench`), as
for a robot that does not feel it. Bounds come from the model, as in test_system_sim.py."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import pytest

from exucobot_bridge.analysis.tracking import crossing_delays_s, rms_after_delay_m
from exucobot_bridge.bundled_models.pendulum import theory
from exucobot_bridge.harness.callback_lockstep import CallbackLockstep
from exucobot_bridge.harness.scenario import Scenario
from exucobot_bridge.harness.system_sim import SystemRun, run, runs_identical
from exucobot_bridge.loop.loop_config import LoopConfig, ScriptedPush
from exucobot_bridge.robot.franka_config import FrankaConfig
from exucobot_bridge.robot.mock_panda import MockPandaConfig
from exucobot_bridge.robot.panda_backend import PandaBackend
from hardware import panda_fake
from hardware.panda_fake import FakeLog, Robot

PENDULUM = theory()
TAU_S = MockPandaConfig().velocity_lag_s
FRANKA = FrankaConfig(robot_ip="172.16.0.2", realtime_config="ignore",
                      simulated_user_wrench=True)
PUSH = ScriptedPush((5.0, 0.0, 0.0), 0.5, 0.3)


@pytest.fixture(autouse=True)
def fresh_fake() -> Iterator[None]:
    Robot.log, Robot.refuse, Robot.before_tick = FakeLog(), False, None
    Robot.mock_config = MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0)
    yield


def panda_run(duration_s: float = 6.0) -> SystemRun:
    scenario = Scenario(duration_s=duration_s, push=PUSH)
    scenario = replace(scenario, loop=replace(scenario.loop, backend="panda", franka=FRANKA))
    backend = PandaBackend(FRANKA, library=panda_fake)
    return run(scenario, rig=CallbackLockstep(backend))


def test_the_pushed_pendulum_is_followed_through_the_callback_within_the_lags_residual():
    r = panda_run()
    assert r.fault == "" and r.counters["errors"] == 0, r.last_error
    sent = r.sample_position_base_m[:, 0]
    amplitude = np.abs(sent - sent[0]).max()
    assert amplitude > 0.02, "nothing to track"
    levels = np.linspace(-0.5, 0.5, 11) * amplitude
    delay_s = float(np.median(crossing_delays_s(r.sample_sent_s, sent - sent[0], r.t_s,
                                                r.measured_base_m[:, 0] - sent[0], levels)))
    after = r.t_s > 1.2
    rms = rms_after_delay_m(r.sample_sent_s, sent, r.t_s[after], r.measured_base_m[after, 0],
                            delay_s)
    omega = 2 * math.pi / PENDULUM.damped_period_s
    bound = amplitude * (omega * TAU_S) ** 2 / 2
    print(f"panda: RMS {rms * 1e3:.3f} mm after {delay_s * 1e3:.1f} ms; bound "
          f"{bound * 1e3:.3f} mm; {len(Robot.log.commands)} callbacks")
    assert rms < bound
    # one motion, every command through the callback, ended by the loop with a zero twist
    assert Robot.log.motions == 1 and Robot.log.aborted == []
    assert len(Robot.log.finished_commands) == 1
    assert np.all(Robot.log.finished_commands[0] == 0.0)
    assert Robot.log.limit_rate == [False]
    # robot time advanced one millisecond per harness tick: no tick missed or doubled
    assert r.counters["missed_ticks"] == 0


def test_the_same_push_through_the_callback_is_bit_identical_on_rerun():
    first = panda_run(3.0)
    Robot.log = FakeLog()
    assert runs_identical(first, panda_run(3.0))


def test_a_stepped_loop_config_with_a_callback_rig_is_refused_by_name():
    backend = PandaBackend(FRANKA, library=panda_fake)
    with pytest.raises(Exception, match="with a robot rig"):
        run(Scenario(duration_s=0.1, loop=LoopConfig()), rig=CallbackLockstep(backend))
