"""Reading MCAP recordings with clear errors: missing, not MCAP, corrupt, truncated.

A file the recorder could not finish (SIGKILL, full disk) has no footer; its closed chunks are
still readable in order. Readers of this project refuse such a file unless asked to accept it
(`allow_truncated`), and then say how much was readable.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from exucobot_bridge.recording.errors import MissingTopicError, RecordingFileError

TRUNCATED = "truncated: the file ends inside a record and has no footer"


@dataclass(frozen=True)
class RecordedMessage:
    topic: str
    schema_name: str
    """'pkg/msg/Type'"""
    log_time_ns: int
    """when the recorder received it (its wall clock), ns"""
    publish_time_ns: int
    """when the publisher sent it (DDS source timestamp), ns"""
    data: bytes
    """the serialized CDR message"""


@dataclass(frozen=True)
class ChannelInfo:
    topic: str
    schema_name: str
    schema_encoding: str
    message_encoding: str
    metadata: dict[str, str]
    schema_text: str


@dataclass
class ScanResult:
    """What a full pass over a file found."""

    path: Path
    channels: dict[str, ChannelInfo] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    complete: bool = False
    """the file ends with a footer (the recorder finished it)"""
    problem: str = ""
    """why reading stopped early, '' if it did not"""


def _open(path: Path) -> tuple[StreamReader, BinaryIO]:
    if not path.exists():
        raise RecordingFileError(f"{path}: no such file")
    if path.is_dir():
        raise RecordingFileError(f"{path} is a directory, expected an .mcap file")
    stream = path.open("rb")
    try:
        return StreamReader(stream, validate_crcs=True), stream
    except InvalidMagic as exc:
        raise RecordingFileError(f"{path} is not an MCAP file (bad magic bytes)") from exc
    except (McapError, EndOfFile, OSError) as exc:
        raise RecordingFileError(f"{path} cannot be read: {exc or type(exc).__name__}") from exc


def _records(path: Path, scan: ScanResult) -> Iterator[object]:
    reader, stream = _open(path)
    size = path.stat().st_size
    try:
        records = reader.records
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            yield record
    except InvalidMagic as exc:
        if scan.complete:
            return
        raise RecordingFileError(f"{path} is not an MCAP file (bad magic bytes)") from exc
    except EndOfFile:
        scan.problem = TRUNCATED
    except (McapError, ValueError, struct.error, KeyError) as exc:
        # a record cut off by the end of the file reads as a short buffer
        at_end = stream.tell() >= size
        scan.problem = TRUNCATED if at_end else f"corrupt record: {type(exc).__name__}: {exc}"
    except Exception as exc:  # zstandard / lz4 raise their own types on corrupt chunks
        if exc.__class__.__module__.split(".")[0] not in ("zstandard", "lz4", "_zstd"):
            raise
        scan.problem = f"corrupt chunk: {type(exc).__name__}: {exc}"
    finally:
        stream.close()


def iter_recording(path: Path | str, topics: Iterable[str] | None = None,
                   allow_truncated: bool = False, scan: ScanResult | None = None,
                   ) -> Iterator[RecordedMessage]:
    """Every message (of `topics`, if given) in file order. Raises RecordingFileError at the end
    of a file the recorder did not finish, unless `allow_truncated` (then `scan.problem` says
    what was wrong)."""
    path = Path(path)
    wanted = set(topics) if topics is not None else None
    scan = scan if scan is not None else ScanResult(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in _records(path, scan):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
            schema = schemas.get(record.schema_id)
            scan.channels.setdefault(record.topic, ChannelInfo(
                record.topic, schema.name if schema else "", schema.encoding if schema else "",
                record.message_encoding, dict(record.metadata),
                schema.data.decode(errors="replace") if schema else ""))
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                scan.problem = f"corrupt: message of unknown channel id {record.channel_id}"
                break
            scan.counts[channel.topic] = scan.counts.get(channel.topic, 0) + 1
            if wanted is None or channel.topic in wanted:
                info = scan.channels[channel.topic]
                yield RecordedMessage(channel.topic, info.schema_name, record.log_time,
                                      record.publish_time, record.data)
        elif isinstance(record, Metadata):
            scan.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Footer):
            scan.complete = True
    if not scan.complete and not scan.problem:
        scan.problem = "truncated: no footer (the recorder did not finish the file)"
    if scan.problem and not allow_truncated:
        total = sum(scan.counts.values())
        raise RecordingFileError(f"{path} is {scan.problem}; {total} messages were readable "
                                 "before that (accept them with allow_truncated / "
                                 "--allow-truncated)")


def scan_recording(path: Path | str, allow_truncated: bool = False) -> ScanResult:
    """Channels, per-topic message counts and metadata of a file (one pass)."""
    scan = ScanResult(Path(path))
    for _ in iter_recording(path, allow_truncated=allow_truncated, scan=scan):
        pass
    return scan


def require_topic(scan: ScanResult, topic: str, schema_name: str | None = None) -> ChannelInfo:
    """The channel of `topic`, or MissingTopicError listing the topics the file has."""
    info = scan.channels.get(topic)
    if info is None:
        have = ", ".join(sorted(scan.channels)) or "none"
        raise MissingTopicError(f"{scan.path} has no topic {topic} (topics: {have})")
    if schema_name is not None and info.schema_name != schema_name:
        raise MissingTopicError(f"{scan.path}: topic {topic} has type {info.schema_name!r}, "
                                f"expected {schema_name!r}")
    return info
