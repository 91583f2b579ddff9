#!/usr/bin/env python3
"""Web viewer benchmark: state → browser frame latency, bandwidth per client, vr_sync CPU.

vr_sync (a real process; web viewer on, no Exudyn window, the pendulum at 60 Hz states and
frames) mirrors a moving pendulum this script publishes (mbs_sim's QoS, wall-clock stamps);
0, 1 or 2 headless Chromium pages load the page on loopback, and in a last configuration one
page shares the server with a stalled client (completes the WebSocket handshake, never reads).
Per configuration, over the measured window:

* state → browser frame latency p50 / p99: the state's publish stamp to the page's
  requestAnimationFrame time of the first frame that drew it (the page reports it, wall clock,
  the same machine), per page;
* bandwidth per page: bytes sent to it after the scene message, per second connected;
* vr_sync CPU (utime + stime from /proc, % of one core) and the states it applied per second
  (the ROS side: it must not slow down with a slow client).

A session that raised or left nothing to measure is reported as failed with its reason, never
as a figure. Writes benchmarks/results/web_viewer.json.

    .venv/bin/python benchmarks/bench_web_viewer.py [--duration 10]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(ROOT / "exucobot_vr" / "test"))
from bench_common import failure_reason, machine_info, write_result  # noqa: E402

from exucobot_bridge.harness.processes import stop_process  # noqa: E402
from exucobot_bridge.nodes.dds_transport import use_project_transport  # noqa: E402

BIN = Path(sys.prefix) / "bin"
RATE_HZ = 60.0
WARMUP_S = 5.0
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
CONFIGS = (("0 pages", 0, False), ("1 page", 1, False), ("2 pages", 2, False),
           ("1 page + 1 stalled client", 1, True))
if os.environ.get("BENCH_ONLY"):
    CONFIGS = tuple(c for c in CONFIGS if c[0] == os.environ["BENCH_ONLY"])


def cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


def wait_log(path: Path, pattern: str, timeout_s: float, proc: subprocess.Popen[bytes]) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        match = re.search(pattern, path.read_text(errors="replace"))
        if match:
            return match.group(1)
        if proc.poll() is not None:
            raise RuntimeError(f"vr_sync exited ({proc.returncode}): "
                               f"{path.read_text(errors='replace')[-600:]}")
        time.sleep(0.1)
    raise RuntimeError(f"vr_sync did not log {pattern!r} within {timeout_s} s")


def run_session(name: str, pages: int, stalled: bool, duration_s: float, work: Path,
                states: list[object]) -> dict[str, object]:
    from vr_support.chromium import HeadlessChromium
    from vr_support.stalled_client import stalled_client
    from vr_support.state_publisher import StatePublisher

    tag = name.replace(" ", "_").replace("+", "and")
    frame_log = work / f"{tag}.frames.json"
    log_path = work / f"{tag}.vr_sync.log"
    with log_path.open("w") as log:
        node = subprocess.Popen(
            [str(BIN / "vr_sync"), "--ros-args", "-p", "render:=false", "-p", "ee_source:=none",
             "-p", "devices.source:=static", "-p", f"state_rate_hz:={RATE_HZ}",
             "-p", f"tracking.vr_fps:={RATE_HZ}", "-p", "web.enable:=true", "-p", "web.port:=0",
             "-p", f"frame_log:={frame_log}"], stdout=log, stderr=subprocess.STDOUT)
    publisher = None
    browsers: list[HeadlessChromium] = []
    stalled_sock = None
    try:
        url = wait_log(log_path, r"web viewer: serving (http://\S+/)", 300.0, node)
        publisher = StatePublisher(rate_hz=RATE_HZ)
        publisher.hold(states[0])  # type: ignore[arg-type]
        for _ in range(pages):
            browser = HeadlessChromium(640, 480)
            browser.navigate(url)
            browser.wait_until("window.exucobotViewer && window.exucobotViewer.framesDrawn > 10",
                               120.0, "frames drawn")
            browsers.append(browser)
        if stalled:
            stalled_sock = stalled_client(int(url.rsplit(":", 1)[1].strip("/")))
        end = time.monotonic() + WARMUP_S
        i = 0
        while time.monotonic() < end:  # moving: the next state every state period
            publisher.hold(states[i % len(states)])  # type: ignore[arg-type]
            i += 1
            time.sleep(1.0 / RATE_HZ)
        cpu0, t0, t0_ns = cpu_s(node.pid), time.monotonic(), time.time_ns()
        end = t0 + duration_s
        while time.monotonic() < end:
            publisher.hold(states[i % len(states)])  # type: ignore[arg-type]
            i += 1
            time.sleep(1.0 / RATE_HZ)
        cpu1, t1, t1_ns = cpu_s(node.pid), time.monotonic(), time.time_ns()
    finally:
        for browser in browsers:
            browser.close()
        if stalled_sock is not None:
            stalled_sock.close()
        if publisher is not None:
            publisher.close()
        stop_process(node, timeout_s=30.0)
    payload = json.loads(frame_log.read_text())
    frames = np.array(payload["frames"], dtype=float).reshape(-1, 5)
    applied = frames[(frames[:, 0] >= t0_ns) & (frames[:, 0] <= t1_ns)]
    counters = payload["counters"]
    result: dict[str, object] = {
        "configuration": name, "pages": pages, "stalled_client": stalled,
        "state_rate_hz": RATE_HZ, "vr_fps": RATE_HZ, "duration_s": duration_s,
        "vr_sync_cpu_percent_of_one_core": 100.0 * (cpu1 - cpu0) / (t1 - t0),
        "states_applied_per_s": len(applied) / (t1 - t0),
        "scene_bytes": counters["web"]["scene_bytes"], "web": counters["web"],
        "vr_sync_counters": {k: v for k, v in counters.items() if not k.startswith("web")},
    }
    shown = counters.get("web_shown", [])
    clients = counters.get("web_clients", [])
    per_page = []
    for client in {row[0] for row in shown}:
        first_drawn: dict[int, int] = {}
        for who, _seq, stamp_ns, shown_ns, _received in shown:
            if who == client and stamp_ns > 0 and t0_ns <= stamp_ns <= t1_ns:
                first_drawn[stamp_ns] = min(shown_ns, first_drawn.get(stamp_ns, shown_ns))
        latency_ms = np.array([shown - stamp for stamp, shown in first_drawn.items()]) * 1e-6
        stats = next(c for c in clients if c["address"] == client)
        connected_s = (counters["web_closed_ns"] - stats["connected_ns"]) * 1e-9
        per_page.append({
            "client": client, "states_drawn": len(latency_ms),
            "latency_ms": {"p50": float(np.percentile(latency_ms, 50)),
                           "p99": float(np.percentile(latency_ms, 99))}
            if len(latency_ms) else None,
            "bytes_per_s": (stats["bytes_sent"] - result["scene_bytes"]) / connected_s,  # type: ignore[operator]
            "frames_sent": stats["frames_sent"], "frames_dropped": stats["frames_dropped"]})
    result["pages_measured"] = per_page
    result["stalled"] = [c for c in clients if c["address"] not in {row[0] for row in shown}]
    if pages and (len(per_page) != pages or any(p["latency_ms"] is None for p in per_page)):
        raise RuntimeError(f"{name}: {len(per_page)} of {pages} pages reported drawn states in "
                           "the window; nothing to measure")
    return result


def table_rows(results: list[dict[str, object]]) -> list[list[str]]:
    rows = []
    for r in results:
        what = (f"web viewer, pendulum, {RATE_HZ:.0f} Hz states and frames, loopback, "
                f"{r['configuration']}: state → browser frame p50 / p99, states the page "
                "drew/s; bytes/s per page; "
                "vr_sync CPU; states applied/s")
        if "failed" in r:
            rows.append([what, f"failed ({r['failed']})", ""])
            continue
        pages = r["pages_measured"]
        latency = "; ".join(f"{p['latency_ms']['p50']:.1f} / {p['latency_ms']['p99']:.1f} ms, "
                            f"{p['states_drawn'] / r['duration_s']:.0f}/s"
                            for p in pages) or "—"  # type: ignore[index, union-attr, operator]
        bandwidth = "; ".join(f"{p['bytes_per_s'] / 1e3:.1f} kB/s" for p in pages) or "—"  # type: ignore[index, union-attr]
        stalled = r["stalled"]
        extra = (f"; the stalled client: {stalled[0]['frames_sent']} frames sent, "  # type: ignore[index]
                 f"{stalled[0]['frames_dropped']} dropped" if stalled else "")  # type: ignore[index]
        rows.append([what, f"{latency}; {bandwidth}; "
                     f"{r['vr_sync_cpu_percent_of_one_core']:.0f} % of a core; "
                     f"{r['states_applied_per_s']:.1f}{extra}", ""])
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="measured s per session")
    parser.add_argument("--retable", action="store_true",
                        help="only rewrite the summary table of the stored result (no session)")
    args = parser.parse_args()
    if args.retable:
        path = Path(__file__).parent / "results" / "web_viewer.json"
        stored = json.loads(path.read_text())
        stored["table"] = table_rows(stored["results"])
        path.write_text(json.dumps(stored, indent=2) + "\n")
        return 0
    from exucobot_bridge.harness.dds_domain import fresh_domain
    from exucobot_bridge.model import InteractiveModel

    use_project_transport()
    os.environ["ROS_DOMAIN_ID"] = str(fresh_domain())
    sim = InteractiveModel.load("pendulum")
    states = []
    for i in range(int(3 * RATE_HZ)):  # 3 s of a pushed swing, replayed in a loop
        sim.set_wrench([30.0 if i < RATE_HZ else 0.0, 0.0, 0.0])
        sim.step(max(1, round(1.0 / RATE_HZ / sim.step_size_s)))
        states.append(sim.system_state())
    load_before = os.getloadavg()
    results: list[dict[str, object]] = []
    tmp = tempfile.mkdtemp(prefix="bench_web_viewer_")
    try:
        for name, pages, stalled in CONFIGS:
            print(f"-- {name}", flush=True)
            try:
                results.append(run_session(name, pages, stalled, args.duration, Path(tmp),
                                           states))
            except Exception as exc:  # a failed session is reported as failed, not a figure
                results.append({"configuration": name, "failed": failure_reason(exc)})
                print(f"   failed: {failure_reason(exc)}", flush=True)
    finally:
        if os.environ.get("EXUCOBOT_KEEP_BENCH_LOGS"):
            print(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    write_result("web_viewer", {
        "machine": machine_info(), "load_before": load_before, "load_after": os.getloadavg(),
        "results": results, "table": table_rows(results),
        "circumstances": "Chromium renders with SwiftShader (software WebGL, --disable-gpu) on "
        "the same cores as vr_sync and the publisher, so a page's own drawing rate (the states "
        "it drew per second, in the table) is part of its latency; a headset's browser draws "
        "on its own GPU. "
        f"Load average {load_before[0]:.1f} before, {os.getloadavg()[0]:.1f} after "
        f"({os.cpu_count()} cores, shared). The stalled client never reads: the kernel's "
        "loopback socket buffers take its frames (hundreds of kB) before the server's frame "
        "drops begin; test_viewer_server.py shows the drops with larger frames.",
    })
    return 1 if any("failed" in r for r in results) else 0


if __name__ == "__main__":
    with contextlib.suppress(KeyboardInterrupt):
        sys.exit(main())
