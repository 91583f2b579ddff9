"""MCAP writing in rosbag2's `ros2` profile: schemas, channels, chunks, splits, message counts.

Not thread-safe: one thread (the recorder's writer thread) owns a SessionWriter. Chunks are
compressed and indexed; `flush_period_ns` closes the open chunk at least that often, so after a
SIGKILL or a full disk everything up to the last closed chunk stays readable.
"""

from __future__ import annotations

import errno
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from exucobot_bridge.recording.errors import DiskFullError, RecordingFileError
from exucobot_bridge.recording.message_definitions import expanded_definition, schema_name

PROFILE = "ros2"
LIBRARY = "exucobot recorder (python mcap)"
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}


@dataclass(frozen=True)
class ChannelSpec:
    """A topic as the recorder saw it: type 'pkg/msg/Type', the publishers' offered QoS YAML
    and (Jazzy) the type-description hash 'RIHS01_...' ('' if unknown)."""

    topic: str
    type_name: str
    offered_qos_profiles: str
    type_hash: str = ""


@dataclass(frozen=True)
class WriterConfig:
    """split_size_bytes / split_duration_ns: start a new file beyond these (0: never)."""

    chunk_size_bytes: int = 256 * 1024
    compression: str = "zstd"
    flush_period_ns: int = 500_000_000
    split_size_bytes: int = 0
    split_duration_ns: int = 0

    def __post_init__(self) -> None:
        if self.compression not in COMPRESSIONS:
            raise RecordingFileError(f"compression {self.compression!r} is not one of "
                                     f"{sorted(COMPRESSIONS)}")
        for name in ("chunk_size_bytes", "flush_period_ns", "split_size_bytes",
                     "split_duration_ns"):
            if getattr(self, name) < 0:
                raise RecordingFileError(f"{name} must be >= 0, got {getattr(self, name)}")


class _WholeWrites:
    """An unbuffered file whose write() writes everything or raises (os.write may write less)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self.bytes_written = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            self.bytes_written += n
            view = view[n:]
        return len(data)

    def tell(self) -> int:
        return self.bytes_written

    def flush(self) -> None:
        pass

    def close(self) -> None:
        os.close(self._fd)


@dataclass
class _OpenFile:
    path: Path
    stream: _WholeWrites
    writer: Writer
    first_log_time_ns: int | None = None
    channel_ids: dict[str, int] = field(default_factory=dict)
    schema_ids: dict[str, int] = field(default_factory=dict)


def split_path(path: Path, index: int) -> Path:
    """The index-th file of a split recording: session.mcap -> session_0.mcap, session_1.mcap."""
    return path.with_name(f"{path.stem}_{index}{path.suffix}")


def check_writable(path: Path) -> None:
    """Raise RecordingFileError naming the reason if `path` cannot be created and written."""
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise RecordingFileError(f"output {path} is a directory, expected a .mcap file path")
    if not parent.exists():
        try:
            parent.mkdir(parents=True)
        except OSError as exc:
            raise RecordingFileError(f"cannot create the directory of output {path}: "
                                     f"{exc.strerror}") from exc
    if not parent.is_dir():
        raise RecordingFileError(f"cannot write output {path}: {parent} is not a directory")
    if not os.access(parent, os.W_OK):
        raise RecordingFileError(f"cannot write output {path}: {parent} is not writable")


class SessionWriter:
    """Writes messages of registered channels into one MCAP file, or a split series."""

    def __init__(self, path: Path, config: WriterConfig | None = None) -> None:
        self.path = Path(path)
        self.config = config or WriterConfig()
        check_writable(self.path)
        self._split = bool(self.config.split_size_bytes or self.config.split_duration_ns)
        self._channels: dict[str, ChannelSpec] = {}
        self.files: list[Path] = []
        self.written: dict[str, int] = {}
        self._file: _OpenFile | None = None
        self._last_flush_ns = 0
        self._open_next()

    # ------------------------------------------------------------------------------ files
    def _open_next(self) -> None:
        path = split_path(self.path, len(self.files)) if self._split else self.path
        try:
            stream = _WholeWrites(path)
        except OSError as exc:
            raise RecordingFileError(f"cannot open {path} for writing: {exc.strerror}") from exc
        writer = Writer(stream, chunk_size=self.config.chunk_size_bytes,  # type: ignore[arg-type]
                        compression=COMPRESSIONS[self.config.compression])
        self._file = _OpenFile(path, stream, writer)
        self.files.append(path)
        self._guard(lambda: writer.start(profile=PROFILE, library=LIBRARY))
        for topic in self._channels:  # a split file repeats every channel known so far
            self._guard(lambda t=topic: self._channel_id(t))

    def _guard(self, action: Any) -> Any:
        try:
            return action()
        except OSError as exc:
            if exc.errno in (errno.ENOSPC, errno.EDQUOT):
                path = self._file.path if self._file else self.path
                raise DiskFullError(f"disk full writing {path}: recording stopped; the file is "
                                    "readable up to the last complete chunk") from exc
            raise RecordingFileError(f"writing {self.path} failed: {exc}") from exc

    def _finish_file(self, metadata: dict[str, dict[str, str]]) -> None:
        assert self._file is not None
        f = self._file
        self._file = None
        try:
            def finish() -> None:
                for name, values in metadata.items():
                    f.writer.add_metadata(name, values)
                f.writer.finish()  # type: ignore[no-untyped-call]
            self._guard(finish)
        finally:
            f.stream.close()

    # ------------------------------------------------------------------------------ channels
    def add_channel(self, spec: ChannelSpec) -> None:
        """Register a topic; its schema (the expanded definition) is resolved now, so an
        unknown type fails here (MessageDefinitionError), not on its first message."""
        expanded_definition(spec.type_name)
        self._channels[spec.topic] = spec
        self.written.setdefault(spec.topic, 0)
        self._guard(lambda: self._channel_id(spec.topic))  # in the file before its messages

    def _channel_id(self, topic: str) -> int:
        assert self._file is not None
        f = self._file
        cid = f.channel_ids.get(topic)
        if cid is not None:
            return cid
        spec = self._channels[topic]
        name = schema_name(spec.type_name)
        sid = f.schema_ids.get(name)
        if sid is None:
            data = expanded_definition(spec.type_name).encode()
            sid = f.writer.register_schema(name=name, encoding="ros2msg", data=data)
            f.schema_ids[name] = sid
        metadata = {"offered_qos_profiles": spec.offered_qos_profiles}
        if spec.type_hash:
            metadata["topic_type_hash"] = spec.type_hash
        cid = f.writer.register_channel(topic=topic, message_encoding="cdr", schema_id=sid,
                                        metadata=metadata)
        f.channel_ids[topic] = cid
        return cid

    # ------------------------------------------------------------------------------ messages
    def write(self, topic: str, log_time_ns: int, publish_time_ns: int, data: bytes) -> None:
        """Append one serialized (CDR) message of a registered topic."""
        if self._file is None:
            raise RecordingFileError(f"{self.path}: write after close")
        if topic not in self._channels:
            raise RecordingFileError(f"topic {topic} was not registered with add_channel")
        self._maybe_split(log_time_ns)
        f = self._file
        if f.first_log_time_ns is None:
            f.first_log_time_ns = log_time_ns
        cid = self._channel_id(topic)
        self._guard(lambda: f.writer.add_message(channel_id=cid, log_time=log_time_ns,
                                                 publish_time=publish_time_ns, data=data,
                                                 sequence=self.written[topic]))
        self.written[topic] += 1
        self.flush(log_time_ns, force=False)

    def flush(self, now_ns: int, force: bool = True) -> None:
        """Close the open chunk and hand it to the kernel (survives a SIGKILL of this process);
        without `force` only if the last flush is `flush_period_ns` ago."""
        if not force and now_ns - self._last_flush_ns < self.config.flush_period_ns:
            return
        if self._file is not None:
            f = self._file
            self._guard(f.writer.flush)
        self._last_flush_ns = now_ns

    def _maybe_split(self, log_time_ns: int) -> None:
        if not self._split or self._file is None or self._file.first_log_time_ns is None:
            return
        c = self.config
        too_big = c.split_size_bytes and self._file.stream.bytes_written >= c.split_size_bytes
        too_long = (c.split_duration_ns
                    and log_time_ns - self._file.first_log_time_ns >= c.split_duration_ns)
        if too_big or too_long:
            self._finish_file({})
            self._open_next()

    def abandon(self) -> list[Path]:
        """Stop without a summary (after a DiskFullError): closes the file as it is on disk."""
        if self._file is not None:
            self._file.stream.close()
            self._file = None
        return list(self.files)

    def close(self, metadata: dict[str, dict[str, str]] | None = None) -> list[Path]:
        """Write the summary (index, statistics) and `metadata` records; returns the files."""
        if self._file is not None:
            self._finish_file(metadata or {})
        return list(self.files)
