"""Errors of the recording core; each names the file, topic or type that failed."""

from __future__ import annotations

from exucobot_bridge.errors import ExucobotBridgeError


class RecordingError(ExucobotBridgeError):
    """Base class of recording, replay and report errors."""


class MessageDefinitionError(RecordingError):
    """A message type's .msg definition (or one it depends on) cannot be found or parsed."""


class RecordingFileError(RecordingError):
    """An MCAP file is missing, unreadable, corrupt or truncated; the message says which."""


class MissingTopicError(RecordingError):
    """A topic needed from a recording is not in it; the message lists what is."""


class DiskFullError(RecordingError):
    """Writing stopped because the output device is full; what was flushed stays readable."""
