#!/usr/bin/env python3
"""The translation the loop could render across the workspace (issue 13's per-configuration
limit map), beside the fixed envelope the streamer plays in today; and what computing it costs.

For a grid of end-effector positions around the Panda's ready pose (the knob's orientation
held, joints found by damped least-squares IK from the ready pose), the worst-direction
translation limits the robot's joint limits allow there at rest (`kinematics/joint_rate_map.py`
with margin 1, the loop's own map), and the acceleration along each base axis alone: min /
median / max over the grid. The braking budget a stop gets there (`kinematics/stop_budget.py`,
the loop's `stop_joint_margin`) from 0.5 m/s along ±x, ±y, ±z, the moving configuration's term
included. Cost: one `JointRateMapper.update` per call, and one stop budget, µs of wall time
(p50 / p99 of 5000 calls at configurations along a swing). Writes
benchmarks/results/limit_map.json.

Usage: python benchmarks/bench_limit_map.py [--step-m 0.05]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import pinocchio as pin
from bench_common import machine_info, write_result

from exucobot_bridge.kinematics.joint_rate_map import JointRateMapper
from exucobot_bridge.kinematics.panda_kinematics import READY_Q_RAD, PandaKinematics
from exucobot_bridge.kinematics.stop_budget import JointLimitedStop
from exucobot_bridge.loop.loop_config import READY_POSE_ENVELOPE as BOX
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.trajectory.limit_profiles import FR3, PANDA, LimitProfile

HALF_EXTENT_M = (0.15, 0.20, 0.15)  # the grid: ready pose ± these, base axes


def solve_position(kin: PandaKinematics, target_base_m: np.ndarray,
                   rotation_target: np.ndarray, q_start: np.ndarray) -> np.ndarray | None:
    """Joints that put the EE at `target_base_m` with `rotation_target`, or None."""
    q = q_start.copy()
    for _ in range(200):
        kin.update(q)
        position, rotation = kin.ee_pose()
        error = np.concatenate([target_base_m - position, pin.log3(rotation_target @ rotation.T)])
        if np.linalg.norm(error) < 1e-7:
            low, high = kin.q_min_rad, kin.q_max_rad
            return q if bool(np.all((q > low) & (q < high))) else None
        q = q + kin.joint_velocity_for(error, 1e-2)
    return None


def velocity_product_share(kin: PandaKinematics, q: np.ndarray, profile: LimitProfile,
                           speed_m_s: float, rng: np.random.Generator,
                           directions: int = 8) -> float:
    """The joint acceleration the changing Jacobian adds at `speed_m_s` (dJ⁺/dt · v, by a
    finite difference along the joint motion), as the largest share of a joint's acceleration
    limit over random directions: what the first-order envelope leaves out."""
    ddq = np.asarray(profile.joints.ddq_max_rad_s2)
    kin.update(q)
    rows = kin.damped_pinv(1e-3)[:, :3]
    share = 0.0
    h_s = 1e-5
    for _ in range(directions):
        d = rng.normal(size=3)
        v = speed_m_s * d / np.linalg.norm(d)
        dq = rows @ v
        kin.update(q + dq * h_s)
        term = (kin.damped_pinv(1e-3)[:, :3] - rows) / h_s @ v
        share = max(share, float((np.abs(term) / ddq).max()))
    kin.update(q)
    return share


STOP_SPEED_M_S = 0.5


def _shares(direction: np.ndarray) -> np.ndarray:
    """The stop ramp's per-axis shares for a motion along `direction` (at rest otherwise)."""
    raw = np.maximum(np.abs(direction) / np.linalg.norm(direction), 1e-3)
    return np.asarray(raw / np.linalg.norm(raw))


def stop_budgets(kin: PandaKinematics, stop: JointLimitedStop, q: np.ndarray
                 ) -> list[float]:
    """The stop's braking budget at `q` from STOP_SPEED_M_S along ±x, ±y, ±z (m/s²)."""
    budgets = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            v = np.zeros(3)
            v[axis] = sign * STOP_SPEED_M_S
            budgets.append(stop.acceleration_m_s2(q, v, _shares(v)))
    return budgets


def stats(values: list[float]) -> dict[str, float]:
    return {"min": float(np.min(values)), "median": float(np.median(values)),
            "max": float(np.max(values))}


def limit_map(kin: PandaKinematics, profile: LimitProfile, step_m: float) -> dict[str, object]:
    kin.update(READY_Q_RAD)
    ready_position, ready_rotation = kin.ee_pose()
    axes = [np.arange(-h, h + 1e-9, step_m) for h in HALF_EXTENT_M]
    worst: dict[str, list[float]] = {"velocity_m_s": [], "acceleration_m_s2": [],
                                     "jerk_m_s3": []}
    along: list[list[float]] = [[], [], []]
    unreached = 0
    shares: list[float] = []
    braking: list[list[float]] = [[] for _ in range(6)]
    stop = JointLimitedStop(PandaKinematics(limits=profile), profile,
                            LoopConfig().stop_joint_margin)
    mapper = _mapper(profile)
    rng = np.random.default_rng(13)
    for dx in axes[0]:
        q_row = READY_Q_RAD.copy()
        for dy in axes[1]:
            for dz in axes[2]:
                target = ready_position + np.array([dx, dy, dz])
                q = solve_position(kin, target, ready_rotation, q_row)
                if q is None:
                    unreached += 1
                    continue
                shares.append(velocity_product_share(kin, q, profile, 0.5, rng))
                for i, budget in enumerate(stop_budgets(kin, stop, q)):
                    braking[i].append(budget)
                envelope = mapper.update(q, np.zeros(3))
                for key in worst:
                    worst[key].append(getattr(envelope, key))
                for axis in range(3):
                    along[axis].append(envelope.axis_acceleration_m_s2[axis])
    return {"poses": len(worst["velocity_m_s"]), "unreached": unreached,
            "worst_direction": {k: stats(v) for k, v in worst.items()},
            "velocity_product_share_at_0_5_m_s": stats(shares),
            "axis_acceleration_m_s2": {name: stats(along[i]) for i, name in enumerate("xyz")},
            "stop_budget_from_0_5_m_s_m_s2": {
                name: stats(braking[i]) for i, name in enumerate(("+x", "-x", "+y", "-y",
                                                                   "+z", "-z"))}}


def _mapper(profile: LimitProfile) -> JointRateMapper:
    """The joint map at margin 1 within the robot's own Cartesian limits."""
    return JointRateMapper(PandaKinematics(limits=profile), profile, 1.0,
                           (profile.translation_velocity_m_s,
                            profile.translation_acceleration_m_s2, profile.translation_jerk_m_s3))


def cost_us(calls: int = 5000) -> dict[str, float]:
    qs = [READY_Q_RAD + 0.3 * np.sin(2 * np.pi * i / calls) * np.ones(7) for i in range(calls)]
    mapper = _mapper(PANDA)
    times = []
    for q in qs:
        start = time.perf_counter_ns()
        mapper.update(q, np.zeros(3))
        times.append((time.perf_counter_ns() - start) * 1e-3)
    stop = JointLimitedStop(PandaKinematics(), PANDA, LoopConfig().stop_joint_margin)
    v = np.array([0.3, 0.2, -0.1])
    stop_times = []
    for q in qs:
        start = time.perf_counter_ns()
        stop.acceleration_m_s2(q, v, _shares(v))
        stop_times.append((time.perf_counter_ns() - start) * 1e-3)
    return {"p50_us": float(np.percentile(times, 50)), "p99_us": float(np.percentile(times, 99)),
            "stop_budget_p50_us": float(np.percentile(stop_times, 50)),
            "stop_budget_p99_us": float(np.percentile(stop_times, 99)), "calls": calls}


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--step-m", type=float, default=0.05)
    args = parser.parse_args()
    kin = PandaKinematics()
    loop = LoopConfig()
    maps = {p.name: limit_map(kin, p, args.step_m) for p in (PANDA, FR3)}
    cost = cost_us()
    panda = maps["panda"]["worst_direction"]  # type: ignore[index]
    axis = maps["panda"]["axis_acceleration_m_s2"]  # type: ignore[index]
    table = [
        ["Panda, worst-direction acceleration over the grid: min / median / max",
         f"{panda['acceleration_m_s2']['min']:.2f} / {panda['acceleration_m_s2']['median']:.2f}"
         f" / {panda['acceleration_m_s2']['max']:.2f} m/s² (fixed envelope "
         f"{BOX['envelope_acceleration_m_s2']} m/s²)", ""],
        ["Panda, worst-direction velocity: min / median / max",
         f"{panda['velocity_m_s']['min']:.2f} / {panda['velocity_m_s']['median']:.2f} / "
         f"{panda['velocity_m_s']['max']:.2f} m/s (fixed {BOX['envelope_velocity_m_s']} m/s)", ""],
        ["Panda, acceleration along x / y / z alone (median)",
         f"{axis['x']['median']:.2f} / {axis['y']['median']:.2f} / {axis['z']['median']:.2f}"
         " m/s²", ""],
        ["Panda, joint acceleration the changing Jacobian adds at 0.5 m/s, share of the "
         "joint's limit: median / max over the grid",
         f"{maps['panda']['velocity_product_share_at_0_5_m_s']['median']:.0%} / "  # type: ignore[index]
         f"{maps['panda']['velocity_product_share_at_0_5_m_s']['max']:.0%}", ""],
        ["JointRateMapper.update at rest: p50 / p99",
         f"{cost['p50_us']:.1f} / {cost['p99_us']:.1f} µs",
         f"the loop runs one every {loop.joint_map_ticks} ticks"],
        ["Panda, a stop's braking budget from 0.5 m/s, min / median / max over the grid: "
         "along +x, +y, +z", "; ".join(
             f"{b[k]['min']:.2f} / {b[k]['median']:.2f} / {b[k]['max']:.2f}"
             for b in [maps["panda"]["stop_budget_from_0_5_m_s_m_s2"]]  # type: ignore[index]
             for k in ("+x", "+y", "+z")) + " m/s²",
         f"stop_joint_margin {loop.stop_joint_margin}; the fixed envelope braked at "
         f"{0.9 * BOX['envelope_acceleration_m_s2']:.2f} m/s²"],
        ["one stop budget (a Jacobian and its time variation): p50 / p99",
         f"{cost['stop_budget_p50_us']:.1f} / {cost['stop_budget_p99_us']:.1f} µs",
         "once per stop, in the tick it begins"],
    ]
    write_result("limit_map", {
        "machine": machine_info(),
        "configuration": {"grid_half_extent_m": HALF_EXTENT_M, "step_m": args.step_m,
                          "orientation": "ready pose's, held", "first_order": True},
        "maps": maps, "cost": cost, "table": table})
    for row in table:
        print(" | ".join(row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
