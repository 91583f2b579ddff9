"""The metrics of a session: delay, tracking error, force, buffer and loop health, errors.

Times in ms, lengths in mm, forces in N. The same function serves the report (from an MCAP) and
the session runner (from what its observer received).
"""

from __future__ import annotations

import itertools

import numpy as np

from exucobot_bridge.analysis.tracking import percentiles, tracking
from exucobot_bridge.report.session_data import SessionData

UNITS = {"reference_samples": "1", "sample_rate_hz": "Hz", "tracked_axis": "0=x 1=y 2=z",
         "delay_ms": "ms", "rms_tracking_error_mm": "mm", "peak_reference_excursion_mm": "mm",
         "peak_force_n": "N", "sample_latency_p50_ms": "ms", "sample_latency_p99_ms": "ms",
         "underruns_while_playing": "1", "underruns_total": "1", "limit_clamps": "1",
         "rejected_samples": "1", "skipped_samples": "1", "robot_errors": "1",
         "loop_period_p99_ms": "ms", "loop_period_max_ms": "ms", "loop_periods_over_19_9ms": "1"}


def tracked_axis(data: SessionData) -> int:
    """The axis along which the reference moved most (where delay and error mean something)."""
    if len(data.reference_position_m) == 0:
        return 0
    excursion = np.abs(data.reference_position_m - data.reference_position_m[0]).max(axis=0)
    return int(np.argmax(excursion))


def robot_errors(last_errors: tuple[str, ...]) -> int:
    """Number of distinct robot errors: each change to a new non-empty error text."""
    count = 1 if last_errors and last_errors[0] else 0
    return count + sum(1 for a, b in itertools.pairwise(last_errors) if b and b != a)


def session_metrics(data: SessionData, axis: int | None = None) -> dict[str, float]:
    axis = tracked_axis(data) if axis is None else axis
    ref_t, ref = data.reference_t_s, data.reference_position_m[:, axis]
    ee_t, ee = data.ee_t_s, data.ee_position_m[:, axis]
    # both on the publishers' wall clocks (header stamps), so receipt delay does not enter
    try:
        track = tracking(ref_t, ref, ee_t, ee, max_lag_s=0.4)
        delay, rms, peak = track.delay_s * 1e3, track.rms_error_m * 1e3, track.peak_reference_m
    except ValueError:  # too short for a lag search
        delay, rms, peak = float("nan"), float("nan"), float("nan")
    latency_ms = (data.reference_receipt_s - ref_t) * 1e3
    lat = percentiles(latency_ms)
    s = data.status
    playing = [i for i, state in enumerate(s.state) if state == "PLAYING"]
    under = s.fields["underruns"]
    p99s = s.fields["loop_period_p99"][s.fields["loop_period_p99"] > 0]
    maxes = s.fields["loop_period_max"][s.fields["loop_period_max"] > 0]
    span_s = float(ref_t[-1] - ref_t[0]) if len(ref_t) > 1 else 0.0
    return {
        "reference_samples": float(len(ref)),
        # the average over the session: samples a late timer sends together share one stamp
        "sample_rate_hz": (len(ref_t) - 1) / span_s if span_s > 0.0 else 0.0,
        "tracked_axis": float(axis),
        "delay_ms": delay,
        "rms_tracking_error_mm": rms,
        "peak_reference_excursion_mm": peak * 1e3,
        "peak_force_n": float(np.linalg.norm(data.force_n, axis=1).max())
        if len(data.force_n) else 0.0,
        "sample_latency_p50_ms": lat[0],
        "sample_latency_p99_ms": lat[1],
        "underruns_while_playing": float(under[playing[-1]] - under[playing[0]])
        if playing else 0.0,
        "underruns_total": float(under[-1]) if len(under) else 0.0,
        "limit_clamps": float(s.fields["limit_clamps"][-1]) if len(under) else 0.0,
        "rejected_samples": float(s.fields["rejected_samples"][-1]) if len(under) else 0.0,
        "skipped_samples": float(s.fields["skipped_samples"][-1]) if len(under) else 0.0,
        "robot_errors": float(robot_errors(s.last_error)),
        "loop_period_p99_ms": _histogram_p99_ms(s.period_histogram, s.period_histogram_bin_s)
        if len(s.period_histogram) else
        float(np.median(p99s) * 1e3) if len(p99s) else float("nan"),
        "loop_period_max_ms": float(maxes.max() * 1e3) if len(maxes) else float("nan"),
        "loop_periods_over_19_9ms": float(s.period_histogram[-1])
        if len(s.period_histogram) else float("nan"),
    }


def _histogram_p99_ms(hist: np.ndarray, bin_s: float) -> float:
    """The 99th percentile of every loop period of the session (upper bin edge), ms."""
    n = int(hist.sum())
    if n == 0:
        return float("nan")
    return float((np.searchsorted(np.cumsum(hist), 0.99 * n) + 1) * bin_s * 1e3)


def format_table(metrics: dict[str, float]) -> str:
    width = max(len(k) for k in metrics)
    return "\n".join(f"  {k:<{width}}  {v:10.3f}  {UNITS.get(k, '')}" for k, v in metrics.items())
