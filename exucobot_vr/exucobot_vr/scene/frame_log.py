"""FrameLog: what each render frame showed, for tests and the benchmark (JSON at close)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class FrameLog:
    """One row per frame that applied a new state:
    ``[render_ns, stamp_ns, receive_ns, step, sim_time_s]`` -- render_ns is the wall clock of the
    render tick that applied the state, stamp_ns the simulation's publish stamp, receive_ns when
    the subscription callback got it."""

    frames: list[tuple[int, int, int, int, float]] = field(default_factory=list)
    ticks: list[tuple[int, int]] = field(default_factory=list)
    """Every render tick: ``[render_ns, shown_stamp_ns]`` (0 before the first state)."""
    stale_frames: int = 0
    render_ticks: int = 0

    def add(self, render_ns: int, stamp_ns: int, receive_ns: int, step: int,
            sim_time_s: float) -> None:
        self.frames.append((render_ns, stamp_ns, receive_ns, step, sim_time_s))

    def tick(self, render_ns: int) -> None:
        self.render_ticks += 1
        self.ticks.append((render_ns, self.frames[-1][1] if self.frames else 0))

    def write(self, path: Path, counters: dict[str, object]) -> None:
        payload = {"columns": ["render_ns", "stamp_ns", "receive_ns", "step", "sim_time_s"],
                   "frames": self.frames, "ticks": self.ticks, "render_ticks": self.render_ticks,
                   "stale_frames": self.stale_frames, "counters": counters}
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(payload))
        tmp.replace(path)
