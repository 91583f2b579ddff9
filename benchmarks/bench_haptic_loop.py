#!/usr/bin/env python3
"""Haptic loop benchmark: reference -> measured delay, force -> first motion, tracking, underruns.

Each configuration runs the real system (mbs_sim + franka_bridge with the mock Panda, separate
processes, Fast DDS) for `--duration` seconds with a scripted 5 N push along +x, optionally with
jitter_relay between mbs_sim and the bridge (the thesis's measured network jitter: mean 10 ms,
σ 8 ms, max 71 ms). Writes benchmarks/results/haptic_loop.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

from exucobot_bridge.analysis.tracking import crossing_delays_s
from exucobot_bridge.harness.session import SessionSpec, header_s, run_session, summarise
from exucobot_bridge.nodes.dds_transport import use_project_transport

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).parent))
from bench_common import failed_sessions_note, failure_reason, machine_info, write_result  # noqa: E402

ADAPT10 = ("-p", "streamer.adapt_target_fill:=true", "-p", "streamer.min_target_fill:=3",
           "-p", "streamer.max_target_fill:=10", "-p", "streamer.capacity:=16")
CONFIGS = {
    # name: (sample_rate_hz, target_fill, jitter, extra bridge args)
    "thesis_30hz_fill3": (30.0, 3, False, ()),
    "thesis_30hz_fill3_jitter": (30.0, 3, True, ()),
    "default_200hz_fill4": (200.0, 4, False, ()),
    "default_200hz_fill4_jitter": (200.0, 4, True, ()),
    "200hz_fill3": (200.0, 3, False, ()),
    "100hz_fill3_adaptive10_jitter": (100.0, 3, True, ADAPT10),
    "250hz_fill3": (250.0, 3, False, ()),
    "200hz_fill2": (200.0, 2, False, ()),
}


def force_onset_s(result, threshold_n: float = 0.5) -> float:
    """Loop-clock time of the first wrench deviating > threshold_n from its resting value."""
    _, w = result.stamps_and("/franka/external_wrench", lambda m: (
        header_s(m), m.wrench.force.x, m.wrench.force.y, m.wrench.force.z))
    rest_f = np.median(w[: max(10, len(w) // 10), 1:], axis=0)
    onset = np.nonzero(np.linalg.norm(w[:, 1:] - rest_f, axis=1) > threshold_n)[0]
    return float(w[onset[0], 0]) if len(onset) else float("nan")


def force_to_command_ms(result, threshold_m_s: float = 1e-3) -> float:
    """Force onset -> first commanded twist faster than threshold_m_s (the robot is told to
    move; thesis §3.3.2 measured ≈170 ms from force above threshold to acceleration)."""
    t_force = force_onset_s(result)
    _, tw = result.stamps_and("/franka/commanded_twist", lambda m: (
        header_s(m), m.twist.linear.x, m.twist.linear.y, m.twist.linear.z))
    moving = np.nonzero((tw[:, 0] > t_force) & (np.linalg.norm(tw[:, 1:], axis=1)
                                                > threshold_m_s))[0]
    return float((tw[moving[0], 0] - t_force) * 1e3) if len(moving) else float("nan")


def force_to_motion_ms(result, threshold_n: float = 0.5, threshold_m: float = 2e-4) -> float:
    """From the first wrench deviating > threshold_n from its resting value to the first pose
    deviating > threshold_m, both stamped by the control loop's wall clock."""
    _, w = result.stamps_and("/franka/external_wrench", lambda m: (
        header_s(m), m.wrench.force.x, m.wrench.force.y, m.wrench.force.z))
    _, p = result.stamps_and("/franka/ee_pose", lambda m: (
        header_s(m), m.pose.position.x, m.pose.position.y, m.pose.position.z))
    rest_f = np.median(w[: max(10, len(w) // 10), 1:], axis=0)
    onset = np.nonzero(np.linalg.norm(w[:, 1:] - rest_f, axis=1) > threshold_n)[0]
    if not len(onset):
        return float("nan")
    t_force = w[onset[0], 0]
    before = p[p[:, 0] < t_force]
    if not len(before):
        return float("nan")
    moved = np.nonzero((p[:, 0] > t_force)
                       & (np.linalg.norm(p[:, 1:] - before[-1, 1:], axis=1) > threshold_m))[0]
    return float((p[moved[0], 0] - t_force) * 1e3) if len(moved) else float("nan")


def crossing_delay_ms(result) -> float:
    """Median delay of the EE's x behind the reference's x at level crossings (±50 % of the
    reference's peak around its first sample), both on their publishers' wall clocks, ms: the
    estimator bench_system_sim.py uses in simulated time."""
    _, ref = result.stamps_and("/exucobot/reference", lambda m: (header_s(m), m.position.x))
    _, ee = result.stamps_and("/franka/ee_pose", lambda m: (header_s(m), m.pose.position.x))
    if len(ref) < 2 or len(ee) < 2:
        return float("nan")
    x0 = ref[0, 1]
    levels = np.linspace(-0.5, 0.5, 11) * np.abs(ref[:, 1] - x0).max()
    d = crossing_delays_s(ref[:, 0], ref[:, 1] - x0, ee[:, 0], ee[:, 1] - x0, levels)
    return float(np.median(d) * 1e3) if len(d) else float("nan")


MAX_LAG_MS = 400.0  # report/metrics.py's lag search (max_lag_s=0.4)
HEADLINE = ("delay_ms", "rms_tracking_error_mm", "force_to_first_command_ms",
            "force_to_first_motion_ms")


def session_failure(metrics: dict[str, object], duration_s: float, rate_hz: float) -> str | None:
    """Why a session's figures are not figures (None if they are): too few samples observed
    (it ended early), no push to track, or an analysis that found nothing."""
    expected = duration_s * rate_hz
    samples = float(metrics["reference_samples"])  # type: ignore[arg-type]
    if samples < 0.9 * expected:
        return f"incomplete: {samples:.0f} of {expected:.0f} reference samples observed"
    peak = float(metrics["peak_reference_excursion_mm"])  # type: ignore[arg-type]
    if not peak >= 1.0:
        return f"no push to track: the reference moved {peak:.1f} mm"
    missing = [k for k in HEADLINE if np.isnan(float(metrics[k]))]  # type: ignore[arg-type]
    if missing:
        return f"analysis failed: no {', '.join(missing)}"
    if float(metrics["delay_ms"]) >= MAX_LAG_MS - 1.0:  # type: ignore[arg-type]
        return f"analysis failed: delay at the lag search's limit ({MAX_LAG_MS:.0f} ms)"
    return None


def summarise_repeats(runs: list[dict[str, object]]) -> dict[str, object]:
    """Medians over the complete sessions; failed ones are counted and named, never figures."""
    ok = [r for r in runs if not r.get("failed")]
    reasons = [str(r["failed"]) for r in runs if r.get("failed")]
    out: dict[str, object] = {"sessions": len(runs), "sessions_failed": len(reasons),
                              "failure_reasons": reasons,
                              "failed_note": failed_sessions_note(reasons, len(runs))}
    if not ok:
        out["median_of_repeats"] = None
        return out
    numeric = [k for k, v in ok[0].items() if isinstance(v, float)]
    summary = {k: float(np.nanmedian([float(r[k]) for r in ok])) for k in numeric}  # type: ignore[arg-type]
    summary["delay_ms_min"] = float(min(float(r["delay_ms"]) for r in ok))  # type: ignore[arg-type]
    summary["delay_ms_max"] = float(max(float(r["delay_ms"]) for r in ok))  # type: ignore[arg-type]
    summary["underruns_while_playing_max"] = float(max(
        float(r["underruns_while_playing"]) for r in ok))  # type: ignore[arg-type]
    summary["robot_errors_max"] = float(max(float(r["robot_errors"]) for r in ok))  # type: ignore[arg-type]
    out["median_of_repeats"] = summary
    return out


def one_session(name: str, repeat: int, spec: SessionSpec, jitter: bool,
                rate_hz: float) -> dict[str, object]:
    """One session's metrics, or {"failed": reason} (with what metrics there are) if it raised,
    missed its start, produced no data or its analysis failed."""
    try:
        result = run_session(spec, ROOT / "runs" / f"bench-{name}-{repeat}",
                             relay=["jitter_relay", "-p", f"seed:={repeat}"] if jitter else None)
    except Exception as exc:  # SessionStartMissed, NodeExited, a timeout...: a failed session
        return {"failed": failure_reason(exc)}
    if not result.observer.get("/franka/status"):
        return {"failed": "no data: no /franka/status received"}
    try:
        metrics: dict[str, object] = dict(summarise(result))
        metrics["crossing_delay_ms"] = crossing_delay_ms(result)
        metrics["force_to_first_motion_ms"] = force_to_motion_ms(result)
        metrics["force_to_first_command_ms"] = force_to_command_ms(result)
    except Exception as exc:  # no data to analyse
        return {"failed": f"analysis failed: {failure_reason(exc)}"}
    rtf = [ln for ln in result.sim.log().splitlines() if "real-time factor" in ln]
    metrics["mbs_sim_log"] = rtf[-1] if rtf else ""
    reason = session_failure(metrics, spec.duration_s, rate_hz)
    if reason:
        metrics["failed"] = reason
    return metrics


def configuration(rate: float, fill: int, jitter: bool, extra: tuple[str, ...]) -> dict:
    return {"sample_rate_hz": rate, "target_fill": fill,
            "network_jitter": ("normal mean 10 ms, sd 8 ms, clipped to [0, 71] ms, in order"
                               if jitter else "none (loopback)"),
            "extra": list(extra)}


def revalidate(path: Path) -> int:
    """Judge the stored repeats of `path` by today's rules (session_failure) and rewrite it,
    keeping its date: figures of failed sessions leave the medians."""
    d = json.loads(path.read_text())
    for entry in d["results"].values():
        rate = float(entry["configuration"]["sample_rate_hz"])
        for r in entry["repeats"]:
            if not r.get("failed"):
                reason = session_failure(r, float(d["duration_s"]), rate)
                if reason:
                    r["failed"] = reason
        entry.update(summarise_repeats(entry["repeats"]))
    d["revalidated"] = ("repeats judged by session_failure() of bench_haptic_loop.py after the "
                        "run; the figures are the run's")
    path.write_text(json.dumps(d, indent=2, default=float) + "\n")
    print(f"rewrote {path}")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=12.0)
    parser.add_argument("--only", nargs="*", default=None)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--name", default="haptic_loop",
                        help="results/<name>.json (another name keeps the main result)")
    parser.add_argument("--revalidate", action="store_true",
                        help="only judge the stored results' repeats again (no sessions)")
    args = parser.parse_args()
    path = ROOT / "benchmarks" / "results" / f"{args.name}.json"
    if args.revalidate:
        return revalidate(path)
    use_project_transport()
    results = json.loads(path.read_text())["results"] if args.only and path.exists() else {}
    load_before = os.getloadavg()
    for name, (rate, fill, jitter, extra) in CONFIGS.items():
        if args.only and name not in args.only:
            continue
        spec = SessionSpec(
            duration_s=args.duration,
            bridge_args=("-p", f"streamer.target_fill:={fill}", "-p", "twist_rate_hz:=500.0",
                         *extra),
            sim_args=("-p", f"sample_rate_hz:={rate}"),
            reference_topic="/exucobot/reference_delayed" if jitter else "/exucobot/reference")
        runs = [one_session(name, repeat, spec, jitter, rate) for repeat in range(args.repeats)]
        entry = {"repeats": runs, **summarise_repeats(runs),
                 "configuration": configuration(rate, fill, jitter, extra)}
        results[name] = entry
        summary = entry["median_of_repeats"]
        if summary is None:
            print(f"{name}: failed ({entry['failed_note']})", flush=True)
            continue
        print(f"{name}: delay {summary['delay_ms']:.0f} ms ({summary['delay_ms_min']:.0f}-"
              f"{summary['delay_ms_max']:.0f}), force->command "
              f"{summary['force_to_first_command_ms']:.0f} ms, force->motion "
              f"{summary['force_to_first_motion_ms']:.0f} ms, rms "
              f"{summary['rms_tracking_error_mm']:.2f} mm, underruns max "
              f"{summary['underruns_while_playing_max']:.0f}, errors max "
              f"{summary['robot_errors_max']:.0f}; {entry['failed_note']}", flush=True)
    write_result(args.name, {
        "description": __doc__.strip().splitlines()[0],
        "units": {"*_ms": "ms", "*_mm": "mm", "*_n": "N", "*_hz": "Hz"},
        "duration_s": args.duration, "repeats": args.repeats,
        "note": ("the mock Panda's velocity lag (15 ms, robot/mock_panda.py) is part of every "
                 "delay; stamps are the publishers' wall clocks; a session that raised, missed "
                 "its start, ended early or whose analysis found nothing is listed with "
                 "'failed': reason and left out of median_of_repeats"),
        "load_average_1_5_15_before_after": [list(load_before), list(os.getloadavg())],
        "machine": machine_info(), "results": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
