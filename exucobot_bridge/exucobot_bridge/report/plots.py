"""The report's figures (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from exucobot_bridge.report.session_data import SessionData

AXES = "xyz"


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _t0(data: SessionData) -> float:
    starts = [a[0] for a in (data.reference_t_s, data.ee_t_s, data.wrench_t_s) if len(a)]
    return min(starts) if starts else 0.0


def tracking_figure(data: SessionData, out: Path) -> Path:
    """Reference vs measured end-effector position per axis, and the force (thesis Fig. 3.10)."""
    t0 = _t0(data)
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    origin = data.reference_position_m[0] if len(data.reference_position_m) else np.zeros(3)
    for i, ax in enumerate(axes[:3]):
        ax.plot(data.reference_t_s - t0, (data.reference_position_m[:, i] - origin[i]) * 1e3,
                label="reference (mbs_sim)", lw=1.2)
        ax.plot(data.ee_t_s - t0, (data.ee_position_m[:, i] - origin[i]) * 1e3,
                label="measured end effector", lw=1.0, ls="--")
        ax.set_ylabel(f"{AXES[i]} − start [mm]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right")
    for i in range(3):
        axes[3].plot(data.wrench_t_s - t0, data.force_n[:, i], label=f"F{AXES[i]}", lw=0.8)
    axes[3].set_ylabel("external force [N]")
    axes[3].set_xlabel("time [s]")
    axes[3].legend(loc="upper right")
    axes[3].grid(alpha=0.3)
    fig.suptitle("Reference vs measured end-effector position (base frame) and applied force")
    return _save(fig, out / "tracking.png")


def buffer_figure(data: SessionData, out: Path) -> Path:
    """Jitter-buffer fill and target over time, underruns marked."""
    s = data.status
    fig, ax = plt.subplots(figsize=(10, 3.5))
    if len(s.t_s):
        t = s.t_s - _t0(data)
        ax.step(t, s.fields["buffer_fill"], where="post", label="buffer fill")
        ax.step(t, s.fields["buffer_target"], where="post", label="target fill", ls="--")
        new = np.flatnonzero(np.diff(s.fields["underruns"]) > 0) + 1
        if len(new):
            ax.plot(t[new], s.fields["buffer_fill"][new], "rv", label="underrun")
        ax.legend(loc="upper right")
    else:
        ax.text(0.5, 0.5, "no /franka/status in this recording", ha="center",
                transform=ax.transAxes)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("samples [1]")
    ax.set_title("Buffer fill (StreamerStatus)")
    ax.grid(alpha=0.3)
    return _save(fig, out / "buffer.png")


def latency_figure(data: SessionData, out: Path) -> Path:
    """Histogram of reference-sample latency, publish stamp → recorder receipt (Fig. 3.15/5.3)."""
    latency_ms = (data.reference_receipt_s - data.reference_t_s) * 1e3
    fig, ax = plt.subplots(figsize=(7, 3.5))
    if len(latency_ms):
        ax.hist(latency_ms, bins=60, color="tab:blue")
        ax.axvline(float(np.percentile(latency_ms, 99)), color="r", ls="--", label="p99")
        ax.legend()
    ax.set_xlabel("latency, publish → receipt [ms]")
    ax.set_ylabel("samples [1]")
    ax.set_title("Reference sample latency")
    return _save(fig, out / "latency.png")


def loop_period_figure(data: SessionData, out: Path) -> Path:
    """The 1 kHz loop's period statistics per status window (mean, p99, max)."""
    s = data.status
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.5))
    if len(s.t_s):
        t = s.t_s - _t0(data)
        for name in ("loop_period_mean", "loop_period_p99", "loop_period_max"):
            a1.plot(t, s.fields[name] * 1e3, label=name.removeprefix("loop_period_"))
        a1.legend(loc="upper right")
    a1.set_xlabel("time [s]")
    a1.set_ylabel("loop period [ms]")
    a1.set_title("Loop period per status window")
    hist, bin_s = s.period_histogram, s.period_histogram_bin_s
    if len(hist) and hist.sum() > 0:
        edges_ms = np.arange(len(hist)) * bin_s * 1e3
        a2.bar(edges_ms, hist, width=bin_s * 1e3, align="edge", color="tab:orange")
        a2.set_yscale("log")
        a2.set_xlabel(f"loop period [ms] (last bin: ≥ {edges_ms[-1]:.1f} ms)")
        a2.set_ylabel("periods [1]")
        a2.set_title(f"Every loop period ({int(hist.sum())} ticks)")
    else:
        maxes = s.fields["loop_period_max"] * 1e3
        if len(maxes):
            a2.hist(maxes[maxes > 0], bins=40, color="tab:orange")
        a2.set_xlabel("longest period of a window [ms]")
        a2.set_ylabel("windows [1]")
        a2.set_title("Histogram of window maxima (no per-tick histogram recorded)")
    return _save(fig, out / "loop_period.png")


def all_figures(data: SessionData, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    return [tracking_figure(data, out), buffer_figure(data, out), latency_figure(data, out),
            loop_period_figure(data, out)]
