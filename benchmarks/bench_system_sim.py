#!/usr/bin/env python3
"""Haptic loop in simulated time: delay, tracking and counters of every haptic-loop configuration.

Each configuration of bench_haptic_loop.py (same sample rate, target fill, streamer settings,
scripted 5 N push along +x at the same time after the first sample, and for its jitter runs the
thesis's network on the mbs_sim → bridge link) runs once in `harness.system_sim` (one process,
virtual clock: the real mbs_sim core, Exudyn model, control loop and mock Panda), so the
algorithm's delay can be told apart from the share a loaded machine adds in the real-process
runs. Figures: the EE's and the streamer reference's delay behind the UIP mbs_sim sent (median
of level-crossing delays, as test/harness/test_system_sim.py measures them), the RMS of the EE
against the sent UIP shifted by that delay, the EE's delay and RMS by the real-process
benchmark's cross-correlation (report/metrics.py) on the same signals, the loop's counters,
and the harness's speed (simulated s per wall s). Writes benchmarks/results/system_sim.json.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from exucobot_bridge.analysis.tracking import crossing_delays_s, rms_after_delay_m, tracking
from exucobot_bridge.harness.scenario import Links, Scenario
from exucobot_bridge.harness.session import SessionSpec
from exucobot_bridge.harness.system_sim import SystemRun, run
from exucobot_bridge.harness.transport import THESIS_NETWORK
from exucobot_bridge.loop.loop_config import ScriptedPush
from exucobot_bridge.simulation.sim_session import SimSessionConfig

sys.path.insert(0, str(Path(__file__).parent))
from bench_common import failure_reason, machine_info, write_result
from bench_haptic_loop import CONFIGS

# jitter_relay delivers in order (as the real-process jitter runs do); the harness's thesis
# network is log-normal where the relay draws a clipped normal, same mean, σ and maximum
JITTER_LINK = replace(THESIS_NETWORK, in_order=True)


def streamer_overrides(extra: tuple[str, ...]) -> dict[str, object]:
    """`-p streamer.<field>:=<value>` bridge arguments as StreamerConfig fields."""
    out: dict[str, object] = {}
    for arg in extra:
        if not arg.startswith("streamer."):
            continue
        key, value = arg.removeprefix("streamer.").split(":=", 1)
        out[key] = value == "true" if value in ("true", "false") else (
            int(value) if value.lstrip("-").isdigit() else float(value))
    return out


def scenario_of(rate_hz: float, fill: int, jitter: bool, extra: tuple[str, ...],
                session_s: float) -> Scenario:
    """The real-process configuration as a scenario: `session_s` after the model started."""
    spec = SessionSpec()
    base = Scenario()
    streamer = replace(base.loop.streamer, target_fill=fill, **streamer_overrides(extra))
    return Scenario(
        duration_s=session_s + 1.0,  # + mbs_sim's calibration before its first sample
        session=replace(SimSessionConfig(), sample_rate_hz=rate_hz),
        links=Links(reference=JITTER_LINK) if jitter else Links(),
        push=ScriptedPush(spec.push_force_n, spec.push_start_s, spec.push_duration_s),
        loop=replace(base.loop, streamer=streamer))


def delays_ms(r: SystemRun, series: str) -> np.ndarray:
    """Crossing delays of `series` (x) behind the sent UIP's x, ms (levels ±50 % of its peak)."""
    x0 = r.sample_position_base_m[0, 0]
    sent = r.sample_position_base_m[:, 0] - x0
    levels = np.linspace(-0.5, 0.5, 11) * np.abs(sent).max()
    return 1e3 * crossing_delays_s(r.sample_sent_s, sent, r.t_s,
                                   getattr(r, series)[:, 0] - x0, levels)


def figures(r: SystemRun) -> dict[str, object]:
    ee, ref = delays_ms(r, "measured_base_m"), delays_ms(r, "reference_base_m")
    if not len(ee) or not len(ref):
        raise ValueError("no level crossings: the UIP did not move")
    x0 = r.sample_position_base_m[0, 0]
    rms = rms_after_delay_m(r.sample_sent_s, r.sample_position_base_m[:, 0] - x0, r.t_s,
                            r.measured_base_m[:, 0] - x0, float(np.median(ee)) * 1e-3)
    # the real-process benchmark's estimator (report/metrics.py: cross-correlation, lag ≤ 0.4 s)
    # on the same pair of signals: the UIP as sent, the measured EE
    xcorr = tracking(r.sample_sent_s, r.sample_position_base_m[:, 0], r.t_s,
                     r.measured_base_m[:, 0], max_lag_s=0.4)
    sim_s = float(r.t_s[-1] + 1e-3)
    return {
        "ee_delay_ms": float(np.median(ee)), "ee_delay_ms_min": float(ee.min()),
        "ee_delay_ms_max": float(ee.max()), "crossings": len(ee),
        "reference_delay_ms": float(np.median(ref)),
        "rms_after_delay_mm": rms * 1e3,
        "ee_delay_xcorr_ms": xcorr.delay_s * 1e3,
        "rms_after_xcorr_delay_mm": xcorr.rms_error_m * 1e3,
        "peak_uip_excursion_mm": float(np.abs(r.sample_position_base_m[:, 0] - x0).max() * 1e3),
        "model_start_s": r.model_start_s, "samples_sent": len(r.sample_sent_s),
        "counters": r.counters, "fault": r.fault,
        "reference_link": {k: v for k, v in vars(r.links["reference"]).items()},
        "simulated_s": sim_s, "wall_s": r.wall_s, "speed": sim_s / r.wall_s}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=12.0,
                        help="s after the first sample, as bench_haptic_loop.py --duration")
    parser.add_argument("--only", nargs="*", default=None)
    args = parser.parse_args()
    results: dict[str, dict[str, object]] = {}
    failed = 0
    load_before = os.getloadavg()
    for name, (rate, fill, jitter, extra) in CONFIGS.items():
        if args.only and name not in args.only:
            continue
        scenario = scenario_of(rate, fill, jitter, extra, args.duration)
        configuration = {
            "sample_rate_hz": rate, "target_fill": fill, "streamer": streamer_overrides(extra),
            "reference_link": (f"{JITTER_LINK} (thesis network, log-normal, in order)"
                               if jitter else "ideal (no delay)"),
            "push": str(scenario.push), "duration_s": scenario.duration_s,
            "seed": scenario.seed}
        try:
            entry: dict[str, object] = {"status": "complete", **figures(run(scenario))}
        except Exception as exc:  # the run or its analysis: reported as failed, with why
            entry = {"status": "failed", "reason": failure_reason(exc)}
            failed += 1
        entry["configuration"] = configuration
        results[name] = entry
        if entry["status"] == "complete":
            c = entry["counters"]
            assert isinstance(c, dict)
            print(f"{name}: EE delay {entry['ee_delay_ms']:.1f} ms, reference "
                  f"{entry['reference_delay_ms']:.1f} ms, RMS {entry['rms_after_delay_mm']:.3f} "
                  f"mm, underruns {c['underruns']}, skipped {c['skipped']}, clamps "
                  f"{c['clamps']}, errors {c['errors']}, {entry['speed']:.2f}× real time",
                  flush=True)
        else:
            print(f"{name}: failed: {entry['reason']}", flush=True)
    write_result("system_sim", {
        "description": __doc__.strip().splitlines()[0],
        "units": {"*_ms": "ms", "*_mm": "mm", "*_s": "s (simulated, wall_s: wall)",
                  "speed": "simulated s per wall s"},
        "note": ("delay of the EE (and of the streamer's reference) behind the UIP mbs_sim sent, "
                 "both on the robot's simulated clock: the algorithm's delay (buffer, "
                 "interpolation, the mock's 15 ms velocity lag, the link) without the machine's "
                 "share; twist_rate_hz of the real-process runs does not apply (the harness "
                 "takes the commanded twist every 1 ms tick)"),
        "load_average_1_5_15_before_after": [list(load_before), list(os.getloadavg())],
        "machine": machine_info(), "results": results})
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
