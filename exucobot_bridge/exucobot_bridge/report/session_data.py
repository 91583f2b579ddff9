"""The time series of one haptic session, read from its MCAP recording (or built from arrays).

Decoding uses mcap_ros2's CDR decoder with the schema text stored in the file, so the report
needs no ROS installation and checks that the recording is self-describing.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from exucobot_bridge.recording.errors import RecordingFileError
from exucobot_bridge.recording.session_reader import (
    ChannelInfo,
    ScanResult,
    iter_recording,
    require_topic,
)

REFERENCE = "/exucobot/reference"
EE_POSE = "/franka/ee_pose"
WRENCH = "/franka/external_wrench"
STATUS = "/franka/status"
REQUIRED = {REFERENCE: "exucobot_interfaces/msg/ReferenceSample",
            EE_POSE: "geometry_msgs/msg/PoseStamped",
            WRENCH: "geometry_msgs/msg/WrenchStamped"}
OPTIONAL = {STATUS: "exucobot_interfaces/msg/StreamerStatus"}
STATUS_FIELDS = ("buffer_fill", "buffer_target", "underruns", "limit_clamps", "rejected_samples",
                 "skipped_samples", "loop_period_mean", "loop_period_p99", "loop_period_max",
                 "loop_overruns")
PROGRESS_MIN_MESSAGES = 50_000


@dataclass(frozen=True)
class StatusSeries:
    """The bridge's StreamerStatus over time (header stamps, s)."""

    t_s: np.ndarray
    fields: dict[str, np.ndarray]
    state: tuple[str, ...]
    last_error: tuple[str, ...]
    period_histogram: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """every loop period of the session, binned: the windows' histograms summed [1]"""
    period_histogram_bin_s: float = 0.0

    @staticmethod
    def empty() -> StatusSeries:
        return StatusSeries(np.zeros(0), {f: np.zeros(0) for f in STATUS_FIELDS}, (), ())


@dataclass(frozen=True)
class SessionData:
    """Positions in the robot base frame (m), forces in N, times on the publishers' wall clocks
    (header stamps, s since the epoch) unless named *_receipt_s (the recorder's receipt)."""

    reference_t_s: np.ndarray
    reference_position_m: np.ndarray
    """(n, 3)"""
    reference_receipt_s: np.ndarray
    ee_t_s: np.ndarray
    ee_position_m: np.ndarray
    """(m, 3)"""
    wrench_t_s: np.ndarray
    force_n: np.ndarray
    """(k, 3)"""
    status: StatusSeries
    source: str = ""
    notes: tuple[str, ...] = field(default=())
    """what is missing or was wrong in the source (shown in the report)"""


def header_s(msg: Any) -> float:
    return float(msg.header.stamp.sec) + float(msg.header.stamp.nanosec) * 1e-9


def _decoder(path: Path, info: ChannelInfo) -> Callable[[bytes], Any]:
    if info.message_encoding != "cdr" or info.schema_encoding != "ros2msg":
        raise RecordingFileError(
            f"{path}: topic {info.topic} is encoded {info.message_encoding!r} with a "
            f"{info.schema_encoding!r} schema; the report reads cdr + ros2msg (the ros2 profile)")
    schema = Schema(id=1, name=info.schema_name, encoding="ros2msg",
                    data=info.schema_text.encode())
    try:
        decoder = DecoderFactory().decoder_for("cdr", schema)
    except Exception as exc:
        raise RecordingFileError(f"{path}: the schema of {info.topic} ({info.schema_name}) "
                                 f"cannot be parsed: {exc}") from exc
    if decoder is None:
        raise RecordingFileError(f"{path}: no decoder for {info.topic} ({info.schema_name})")
    return decoder


def _message_count(path: Path) -> int | None:
    try:
        with path.open("rb") as f:
            summary = make_reader(f).get_summary()
    except Exception:
        return None
    if summary is None or summary.statistics is None:
        return None
    return int(summary.statistics.message_count)


def _vec(v: Any) -> tuple[float, float, float]:
    return (float(v.x), float(v.y), float(v.z))


def load_session(path: Path | str, allow_truncated: bool = False,
                 progress: bool | None = None) -> SessionData:
    """Read the topics the report needs. Missing required topics, wrong types, a corrupt or
    (unless allowed) truncated file raise errors that name the problem."""
    path = Path(path)
    scan = ScanResult(path)
    wanted = [*REQUIRED, *OPTIONAL]
    total = _message_count(path)
    show = progress if progress is not None else (total or 0) >= PROGRESS_MIN_MESSAGES
    bar: Any = None
    if show:
        from tqdm import tqdm
        bar = tqdm(total=total, unit="msg", desc=f"reading {path.name}", file=sys.stderr,
                   mininterval=0.5)
    decoders: dict[str, Callable[[bytes], Any]] = {}
    rows: dict[str, list[Any]] = {t: [] for t in wanted}
    n = 0
    for m in iter_recording(path, wanted, allow_truncated=allow_truncated, scan=scan):
        if m.topic not in decoders:
            expected = {**REQUIRED, **OPTIONAL}[m.topic]
            decoders[m.topic] = _decoder(path, require_topic(scan, m.topic, expected))
        try:
            msg = decoders[m.topic](m.data)
        except Exception as exc:
            raise RecordingFileError(f"{path}: a message of {m.topic} does not decode as "
                                     f"{m.schema_name}: {exc}") from exc
        rows[m.topic].append((m.log_time_ns, msg))
        n += 1
        if bar is not None and n % 1000 == 0:
            bar.update(1000)
    if bar is not None:
        bar.update(n % 1000)
        bar.close()
    for topic, schema in REQUIRED.items():
        require_topic(scan, topic, schema)
        if not rows[topic]:
            raise RecordingFileError(f"{path}: topic {topic} has no messages")
    notes = [f"{path.name} is {scan.problem}"] if scan.problem else []
    if not rows[STATUS]:
        notes.append(f"no {STATUS}: buffer and loop-period plots are empty")
    return from_messages(rows, str(path), tuple(notes))


def _summed_histogram(status: list[Any]) -> tuple[np.ndarray, float]:
    """The sum of the status windows' loop-period histograms (recordings made before the field
    existed have none: empty)."""
    windows = [np.asarray(getattr(m, "loop_period_histogram", []), dtype=np.int64)
               for m in status]
    windows = [w for w in windows if len(w)]
    if not windows or len({len(w) for w in windows}) != 1:
        return np.zeros(0), 0.0
    return np.sum(windows, axis=0), float(status[-1].loop_period_histogram_bin_s)


def from_messages(rows: dict[str, list[tuple[int, Any]]], source: str = "",
                  notes: tuple[str, ...] = ()) -> SessionData:
    """SessionData from (receipt time ns, decoded message) lists keyed by topic; any message
    objects with the ROS field names work (rclpy or mcap_ros2)."""
    ref = rows.get(REFERENCE, [])
    ee = rows.get(EE_POSE, [])
    wr = rows.get(WRENCH, [])
    st = rows.get(STATUS, [])
    status = StatusSeries.empty() if not st else StatusSeries(
        np.array([header_s(m) for _, m in st]),
        # recordings made before a field existed decode without it: 0
        {f: np.array([float(getattr(m, f, 0)) for _, m in st]) for f in STATUS_FIELDS},
        tuple(str(m.state) for _, m in st), tuple(str(m.last_error) for _, m in st),
        *_summed_histogram([m for _, m in st]))
    return SessionData(
        reference_t_s=np.array([header_s(m) for _, m in ref]),
        reference_position_m=np.array([_vec(m.position) for _, m in ref]).reshape(-1, 3),
        reference_receipt_s=np.array([t * 1e-9 for t, _ in ref]),
        ee_t_s=np.array([header_s(m) for _, m in ee]),
        ee_position_m=np.array([_vec(m.pose.position) for _, m in ee]).reshape(-1, 3),
        wrench_t_s=np.array([header_s(m) for _, m in wr]),
        force_n=np.array([_vec(m.wrench.force) for _, m in wr]).reshape(-1, 3),
        status=status, source=source, notes=notes)
