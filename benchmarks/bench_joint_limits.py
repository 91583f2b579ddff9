#!/usr/bin/env python3
"""The streamer within the joint limits of each configuration (issue 13 item 1) beside the
fixed envelope it played in before, side by side in one run: what the robot renders of a model
livelier than the envelope, and what judging every command in joint space costs per tick.

Rendering (simulated-time harness, deterministic): the issue's stiffer model (a 1 kg mass on
200 N/m springs, 2.25 Hz) pushed with 4 N along x, y and z for 0.3 s, 6 s of robot time, with
`LoopConfig(joint_limit_margin=0.0, **READY_POSE_ENVELOPE)` (the fixed 0.5 m/s, 1.5 m/s²,
750 m/s³ box) and with the default joint map: ticks the guard clamped, the farthest the
measured end effector was from the streamer's reference and the RMS of that distance (mm), the
robot's fault if any. Within the joint map also each over-limit policy (issue 13, item 2:
'pursue', the default, 'rejoin', 'track').

Cost (wall time on this machine, µs): one `LimitGuard.limit` at a pendulum-like wish with and
without a joint map (p50 / p99 of 20000), one `JointRateMapper.update` (p50 / p99 of 2000, at
configurations along a swing; the loop runs one every `joint_map_ticks`), and a whole
`ControlLoop.tick` on the mock Panda following a 20 mm, 0.7 Hz swing (p50 / p99 of 5000 ticks)
with either configuration. Writes benchmarks/results/joint_limits.json.

Usage: python benchmarks/bench_joint_limits.py
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace

import numpy as np
from bench_common import machine_info, write_result

from exucobot_bridge.harness.scenario import Scenario
from exucobot_bridge.harness.system_sim import run
from exucobot_bridge.kinematics.joint_rate_map import JointRateMapper
from exucobot_bridge.kinematics.panda_kinematics import READY_Q_RAD, PandaKinematics
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import READY_POSE_ENVELOPE, LoopConfig, ScriptedPush
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.limit_guard import LimitGuard
from exucobot_bridge.trajectory.limit_profiles import PANDA
from exucobot_bridge.trajectory.reference_sample import ReferenceSample

STIFF_SPRING = {"mass_kg": 1.0, "stiffness_x_n_m": 200.0, "stiffness_y_n_m": 200.0,
                "stiffness_z_n_m": 200.0, "damping_x_ns_m": 2.0, "damping_y_ns_m": 2.0,
                "damping_z_ns_m": 2.0}
CONFIGURATIONS = {
    "fixed envelope (0.5 m/s, 1.5 m/s², 750 m/s³)":
        LoopConfig(realtime=False, joint_limit_margin=0.0, **READY_POSE_ENVELOPE),
    "joint map (margin 0.9)": LoopConfig(realtime=False),
}
"""What the guard plays within, side by side (rendering and cost), each with the default
over-limit policy."""
POLICIES = ("pursue", "rejoin", "track")
"""Over-limit policies compared within the joint map (rendering only)."""
CAPS = (PANDA.translation_velocity_m_s, PANDA.translation_acceleration_m_s2,
        PANDA.translation_jerk_m_s3)


def rendering(config: LoopConfig) -> dict[str, dict[str, object]]:
    out: dict[str, dict[str, object]] = {}
    for axis, name in enumerate("xyz"):
        force = [0.0, 0.0, 0.0]
        force[axis] = 4.0
        r = run(Scenario(duration_s=6.0, model="mass_spring_damper", model_params=STIFF_SPRING,
                         push=ScriptedPush((force[0], force[1], force[2]), 0.5, 0.3),
                         loop=replace(config)))
        offset = np.linalg.norm(r.reference_base_m - r.measured_base_m, axis=1)
        swing = r.sample_position_base_m[:, axis] - r.sample_position_base_m[0, axis]
        out[name] = {"clamps": r.counters["clamps"], "rejected": r.counters["rejected"],
                     "max_offset_mm": float(offset.max() * 1e3),
                     "rms_offset_mm": float(np.sqrt(np.mean(offset ** 2)) * 1e3),
                     "reference_swing_mm": float(np.abs(swing).max() * 1e3),
                     "fault": r.fault}
    return out


def _percentiles(times_us: list[float]) -> dict[str, float]:
    return {"p50_us": float(np.percentile(times_us, 50)),
            "p99_us": float(np.percentile(times_us, 99)), "calls": len(times_us)}


def guard_cost() -> dict[str, dict[str, float]]:
    mapper = JointRateMapper(PandaKinematics(0.06, PANDA), PANDA, 0.9, CAPS)
    joint_map = mapper.update(READY_Q_RAD, (0.1, 0.0, 0.0))
    wishes = [0.1 * math.sin(k * 1e-3 * 2 * math.pi * 0.7) for k in range(20000)]
    out = {}
    for label, with_map in (("guard_without_map", False), ("guard_with_map", True)):
        guard = LimitGuard(PANDA, 1e-3, 0.95)
        if with_map:
            guard.set_joint_map(joint_map, CAPS)
        times = []
        for w in wishes:
            start = time.perf_counter_ns()
            guard.limit(w, 0.0, 0.0)
            times.append((time.perf_counter_ns() - start) * 1e-3)
        out[label] = _percentiles(times)
    qs = [READY_Q_RAD + 0.3 * np.sin(2 * np.pi * i / 2000) * np.ones(7) for i in range(2000)]
    times = []
    for q in qs:
        start = time.perf_counter_ns()
        mapper.update(q, (0.2, -0.1, 0.1))
        times.append((time.perf_counter_ns() - start) * 1e-3)
    out["map_update"] = _percentiles(times)
    # as the loop calls it: with the commanded joints' velocity, whose null-space part and
    # its rate the map measures
    joint_velocity = np.full(7, 0.1)
    times = []
    for i, q in enumerate(qs):
        start = time.perf_counter_ns()
        mapper.update(q, (0.2, -0.1, 0.1), joint_velocity, i * 10_000_000)
        times.append((time.perf_counter_ns() - start) * 1e-3)
    out["map_update_measuring_offset"] = _percentiles(times)
    return out


def loop_tick_cost(config: LoopConfig, ticks: int = 5000) -> dict[str, float]:
    config = replace(config, mock=MockPandaConfig(force_noise_std_n=0.0,
                                                  torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    p0 = loop.state.position_base_m.copy()
    omega = 2 * math.pi * 0.7
    times = []
    for tick in range(ticks):
        if tick % 5 == 0:
            t = (tick + 5) * 1e-3
            x = 0.02 * (1 - math.cos(omega * t))
            v = 0.02 * omega * math.sin(omega * t)
            channels.ring.push(ReferenceSample.from_arrays(
                tick // 5, t, 0.005, 0, p0 + np.array([x, 0.0, 0.0]), np.array([v, 0.0, 0.0])))
        start = time.perf_counter_ns()
        loop.tick()
        times.append((time.perf_counter_ns() - start) * 1e-3)
    if loop.state.error is not None:
        raise RuntimeError(f"the swing faulted: {loop.state.error}")
    return _percentiles(times)


def main() -> int:
    renders = {label: rendering(config) for label, config in CONFIGURATIONS.items()}
    joint_map = CONFIGURATIONS["joint map (margin 0.9)"]
    policies = {policy: rendering(replace(joint_map, streamer=replace(
        joint_map.streamer, over_limit_policy=policy))) for policy in POLICIES}
    ticks = {label: loop_tick_cost(config) for label, config in CONFIGURATIONS.items()}
    cost = guard_cost()
    table = []
    for label, per_axis in renders.items():
        table.append([f"stiff model, 4 N push, {label}: clamped ticks along x / y / z",
                      " / ".join(str(per_axis[a]["clamps"]) for a in "xyz"), ""])
        table.append([f"stiff model, {label}: farthest from the reference, x / y / z",
                      " / ".join(f"{per_axis[a]['max_offset_mm']:.1f}" for a in "xyz") + " mm",
                      "faults: " + (", ".join(f"{a}: {per_axis[a]['fault']}" for a in "xyz"
                                              if per_axis[a]["fault"]) or "none")])
    for policy, per_axis in policies.items():
        table.append([f"stiff model, joint map, over_limit_policy '{policy}': farthest from "
                      "the reference / RMS, x / y / z",
                      " / ".join(f"{per_axis[a]['max_offset_mm']:.1f}" for a in "xyz")
                      + " mm; " + " / ".join(f"{per_axis[a]['rms_offset_mm']:.2f}"
                                             for a in "xyz") + " mm",
                      "clamped ticks " + " / ".join(str(per_axis[a]["clamps"]) for a in "xyz")
                      + "; faults: " + (", ".join(f"{a}: {per_axis[a]['fault']}" for a in "xyz"
                                                  if per_axis[a]["fault"]) or "none")])
    for label, t in ticks.items():
        table.append([f"ControlLoop.tick on the mock, 20 mm swing, {label}: p50 / p99",
                      f"{t['p50_us']:.1f} / {t['p99_us']:.1f} µs", ""])
    for key, label in (("guard_without_map", "LimitGuard.limit without a joint map"),
                       ("guard_with_map", "LimitGuard.limit with a joint map"),
                       ("map_update", "JointRateMapper.update (Jacobian and its time variation)"),
                       ("map_update_measuring_offset", "JointRateMapper.update as the loop "
                        "calls it (with the robot's null-space offset)")):
        table.append([f"{label}: p50 / p99",
                      f"{cost[key]['p50_us']:.1f} / {cost[key]['p99_us']:.1f} µs",
                      f"every {LoopConfig().joint_map_ticks} ticks"
                      if key.startswith("map_update") else "every tick"])
    write_result("joint_limits", {
        "machine": machine_info(),
        "configuration": {"model": "mass_spring_damper", "model_params": STIFF_SPRING,
                          "push_n": 4.0, "push_s": 0.3, "duration_s": 6.0,
                          "configurations": list(CONFIGURATIONS), "policies": list(POLICIES)},
        "rendering": renders, "policies": policies, "loop_tick": ticks, "cost": cost,
        "table": table})
    for row in table:
        print(" | ".join(row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
