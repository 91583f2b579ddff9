"""A generated matrix of models livelier than the robot, in closed form, followed by the real
control loop, streamer, limit guard and mock Panda in simulated time: the follower's test
(test/trajectory/test_follower_matrix.py) and benchmark (benchmarks/bench_follower.py).

Point masses on springs (soft to stiff, 0.2-5 kg, light damping) pushed 1-20 N for 0.1-0.3 s
along a random direction (every third along one base axis), and hinged bodies (a rod of
0.2-0.5 m swinging about a horizontal axis above the knob, its angle a damped oscillator
pushed the same way). The reference is known exactly, so a run's series can be held against
an independent yardstick (analysis/offline_follower.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer import FOLLOWER_SHARE
from exucobot_bridge.trajectory.streamer_config import StreamerConfig

SAMPLE_S = 0.005
RUN_S = 3.5
PUSH_AT_S = 0.3


@dataclass(frozen=True)
class GeneratedModel:
    """A damped oscillator (mass on a spring, or a rod's angle) pushed once.

    kind: 'mass' (displacement along `direction`) or 'hinge' (a rod of `length_m` whose tip
    starts at the knob and swings in the plane of `direction` and the vertical)."""

    kind: str
    mass_kg: float
    stiffness_n_m: float
    damping_ratio: float
    force_n: float
    push_s: float
    direction: tuple[float, float, float]
    length_m: float = 0.0

    def coordinate(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The oscillator's displacement (m; for a hinge, the tip's arc length), velocity and
        acceleration at `t_s` (closed form: the response to a rectangular force pulse)."""
        m, k, zeta = self.mass_kg, self.stiffness_n_m, self.damping_ratio
        wn = math.sqrt(k / m)
        wd = wn * math.sqrt(1.0 - zeta * zeta)

        def step(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            tt = np.maximum(t, 0.0)
            e = np.exp(-zeta * wn * tt)
            c, s = np.cos(wd * tt), np.sin(wd * tt)
            x = 1.0 - e * (c + zeta * wn / wd * s)
            v = e * (wn * wn / wd) * s
            a = e * (wn * wn) * (c - zeta * wn / wd * s)
            on = (t > 0.0).astype(float)
            return x * on, v * on, a * on

        x1, v1, a1 = step(t_s - PUSH_AT_S)
        x2, v2, a2 = step(t_s - PUSH_AT_S - self.push_s)
        scale = self.force_n / k
        return scale * (x1 - x2), scale * (v1 - v2), scale * (a1 - a2)

    def reference(self, t_s: np.ndarray, start_m: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration of the knob, (n, 3) each, base frame."""
        s, ds, dds = self.coordinate(t_s)
        u = np.array(self.direction)
        if self.kind == "mass":
            return (start_m + np.outer(s, u), np.outer(ds, u), np.outer(dds, u))
        length = self.length_m  # the rod hangs from a pivot `length` above the knob
        theta, w, alpha = s / length, ds / length, dds / length
        horizontal = np.array([u[0], u[1], 0.0])
        horizontal /= np.linalg.norm(horizontal)
        up = np.array([0.0, 0.0, 1.0])
        p = (start_m + length * (np.outer(np.sin(theta), horizontal)
                                 + np.outer(1.0 - np.cos(theta), up)))
        v = length * (np.outer(np.cos(theta) * w, horizontal) + np.outer(np.sin(theta) * w, up))
        a = length * (np.outer(np.cos(theta) * alpha - np.sin(theta) * w * w, horizontal)
                      + np.outer(np.sin(theta) * alpha + np.cos(theta) * w * w, up))
        return p, v, a


def generated_models(count: int, seed: int = 28) -> list[GeneratedModel]:
    rng = np.random.default_rng(seed)
    models = []
    for i in range(count):
        direction = rng.normal(size=3)
        if i % 3 == 0:  # every third along one base axis alone
            direction = np.eye(3)[i % 2 + (i // 6) % 2]
        direction /= np.linalg.norm(direction)
        kind = "hinge" if i % 4 == 3 else "mass"
        if kind == "hinge":
            direction[2] = 0.0
            direction /= np.linalg.norm(direction)
        models.append(GeneratedModel(
            kind=kind,
            mass_kg=float(np.exp(rng.uniform(math.log(0.2), math.log(5.0)))),
            stiffness_n_m=float(np.exp(rng.uniform(math.log(20.0), math.log(2000.0)))),
            damping_ratio=float(rng.uniform(0.1, 0.3)),
            force_n=float(rng.uniform(1.0, 20.0)),
            push_s=float(rng.choice([0.1, 0.2, 0.3])),
            direction=(float(direction[0]), float(direction[1]), float(direction[2])),
            length_m=float(rng.uniform(0.2, 0.5))))
    return models


def admissible(model: GeneratedModel) -> bool:
    """Within the admission bound (10x the Cartesian limits, 1.7 m/s and 13 m/s²), and the
    knob within 0.25 m of its start: a case beyond is a malformed reference, not a lively
    model."""
    t = np.arange(0.0, RUN_S, SAMPLE_S)
    p, v, a = model.reference(t, np.zeros(3))
    return bool(np.linalg.norm(v, axis=1).max() < 17.0 and np.linalg.norm(a, axis=1).max() < 130
                and np.linalg.norm(p, axis=1).max() < 0.25)


@dataclass(frozen=True)
class FollowRun:
    t_s: np.ndarray
    reference_m: np.ndarray
    commanded_m: np.ndarray
    measured_m: np.ndarray
    fault: str
    rejected: int
    """One run's per-tick series (base frame, m) and the follower's limits at the start."""

    velocity_limits_m_s: tuple[float, float, float]
    acceleration_limits_m_s2: tuple[float, float, float]

    @property
    def worst_velocity_m_s(self) -> float:
        """The joint map's worst-direction speed at the start pose (the follower plans in a
        box inside that ball: FOLLOWER_SHARE / sqrt(3) of it per axis)."""
        return self.velocity_limits_m_s[0] * math.sqrt(3.0) / FOLLOWER_SHARE

    @property
    def worst_acceleration_m_s2(self) -> float:
        return self.acceleration_limits_m_s2[0] * math.sqrt(3.0) / FOLLOWER_SHARE


def follow(model: GeneratedModel, over_limit_policy: str = "follow") -> FollowRun:
    """Play `model`'s reference (200 Hz samples) through the loop with the mock Panda."""
    config = LoopConfig(backend="mock", realtime=False,
                        streamer=replace(StreamerConfig(), over_limit_policy=over_limit_policy),
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    start = loop.state.position_base_m.copy()
    every = round(SAMPLE_S / 1e-3)
    ticks = round(RUN_S / 1e-3)
    t_samples = (np.arange(ticks // every) + 1) * SAMPLE_S
    p, v, a = model.reference(t_samples, start)
    ref = np.zeros((ticks, 3))
    cmd = np.zeros((ticks, 3))
    meas = np.zeros((ticks, 3))
    limits = None
    for tick in range(ticks):
        if tick % every == 0:
            k = tick // every
            channels.ring.push(ReferenceSample.from_arrays(k + 1, float(t_samples[k]), SAMPLE_S,
                                                           0, p[k], v[k], a[k]))
        loop.tick()
        out = loop.streamer.last_output
        ref[tick] = out.path_position_base_m  # the samples' path, no blend
        cmd[tick] = out.commanded_position_base_m
        meas[tick] = loop.state.position_base_m
        if limits is None and tick > 20:
            limits = loop.streamer.follower_limits
        if loop.state.error is not None:
            break
    if limits is None:
        raise RuntimeError("follow: the run ended before the follower had its limits")
    return FollowRun(np.arange(ticks) * 1e-3, ref, cmd, meas, loop.state.error or "",
                     int(loop.streamer.stats.rejected), limits.velocity_m_s,
                     limits.acceleration_m_s2)




def renderable_for_the_last_second(run: FollowRun) -> bool:
    """The reference's last second within half the follower's limits on every axis."""
    last = run.t_s > run.t_s[-1] - 1.0
    v = np.abs(np.diff(run.reference_m[last], axis=0)) / 1e-3
    a = np.abs(np.diff(v, axis=0)) / 1e-3
    return bool((v.max(axis=0) < 0.5 * np.array(run.velocity_limits_m_s)).all()
                and (a.max(axis=0) < 0.5 * np.array(run.acceleration_limits_m_s2)).all())


def beyond_range_m(run: FollowRun, started_s: float = PUSH_AT_S - 0.1) -> tuple[float, ...]:
    """Per axis, how far the measured end effector went beyond the range the reference
    covered (from `started_s` on), m; <= 0 when it stayed within."""
    on = run.t_s > started_s
    ref, meas = run.reference_m[on], run.measured_m[on]
    return tuple(float(max((meas[:, i] - ref[:, i].max()).max(),
                           (ref[:, i].min() - meas[:, i]).max())) for i in range(3))
