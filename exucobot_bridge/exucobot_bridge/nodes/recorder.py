"""recorder: every topic of the system (or a configured list) into MCAP, as rosbag2 would.

Messages are taken serialized (raw subscriptions: no deserialize/serialize round trip) and written
by a writer thread in the `ros2` profile (see recording/session_writer.py). Topics are discovered
while running; each is subscribed with the reliability and durability its publishers offer, and
their offered QoS is kept in the channel metadata. The session's own topics
(nodes/session_topics.py) are subscribed from the start, with the QoS their publishers offer, so
a node started after the recorder is recorded from its first match on, not from whenever the
recorder's next look at the graph finds it. SIGINT/SIGTERM finish the file; a SIGKILL
leaves everything up to the last flushed chunk readable; a full disk stops the recording with an
error and a readable file.
"""

from __future__ import annotations

import importlib
import sys
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.nodes.executors import (
    EXECUTOR_PARAMETER,
    MESSAGE_INFO_EXECUTORS,
    make_executor,
)
from exucobot_bridge.nodes.node_main import run_node
from exucobot_bridge.nodes.params import declare_str_list
from exucobot_bridge.nodes.session_topics import SESSION_TOPICS, SessionTopic
from exucobot_bridge.recording.errors import DiskFullError, RecordingError
from exucobot_bridge.recording.qos_yaml import OfferedQos, offered_qos_yaml
from exucobot_bridge.recording.session_writer import ChannelSpec, SessionWriter, WriterConfig

DEFAULT_EXCLUDE = ["/rosout", "/parameter_events"]


def _duration_ns(d: Any) -> int | None:
    ns = int(d.nanoseconds)
    return None if ns <= 0 or ns >= 9223372036854775807 else ns


BATCH_PERIOD_S = 0.01
"""Messages are taken in batches at most this often, s: a message that wakes the executor
starts a pass that takes every message each subscription holds (with its info), and the pass
then leaves DDS the rest of the period to queue the next ones (each reader keeps queue_depth).
The single-threaded executor costs a few hundred microseconds of Python per pass: one pass per
message took half a core at the bridge's 1 kHz pose (CHANGELOG)."""
DRAIN_QUIET_S = 0.2
"""On a stop, messages are taken until none came for this long, s ..."""
DRAIN_MAX_S = 5.0
"""... or for this long at most, s."""
DRAIN_EMPTY_SPINS = 3
"""Zero-timeout spins in a row that took nothing: the histories are empty (a timer or a
service can take a spin's turn, hence more than one)."""


def offered_qos(profile: QoSProfile) -> OfferedQos:
    def name(policy: Any) -> str:
        return str(policy.name).lower()
    return OfferedQos(history=name(profile.history), depth=int(profile.depth),
                      reliability=name(profile.reliability), durability=name(profile.durability),
                      deadline_ns=_duration_ns(profile.deadline),
                      lifespan_ns=_duration_ns(profile.lifespan),
                      liveliness=name(profile.liveliness),
                      liveliness_lease_duration_ns=_duration_ns(
                          profile.liveliness_lease_duration),
                      avoid_ros_namespace_conventions=bool(
                          profile.avoid_ros_namespace_conventions))


def message_class(type_name: str) -> type:
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)  # type: ignore[no-any-return]


class Recorder(Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        output = str(self.declare_parameter("output", "").value)
        if not output:
            output = f"exucobot_{time.strftime('%Y%m%d-%H%M%S')}.mcap"
        self.output = Path(output).expanduser()
        self.topics = declare_str_list(self, "topics", [])
        self.exclude = declare_str_list(self, "exclude_topics", DEFAULT_EXCLUDE)
        # how often new topics are looked for (rosbag2 polls every 100 ms too)
        discovery_s = float(self.declare_parameter("discovery_period_s", 0.1).value)
        self.queue_depth = int(self.declare_parameter("queue_depth", 10000).value)
        config_values = dict(
            compression=str(self.declare_parameter("compression", "zstd").value),
            chunk_size_bytes=int(self.declare_parameter("chunk_size_kb", 256).value) * 1024,
            flush_period_ns=int(float(self.declare_parameter("flush_period_s", 0.5).value) * 1e9),
            split_size_bytes=int(float(self.declare_parameter("split_size_mb", 0.0).value)
                                 * 1024 * 1024),
            split_duration_ns=int(float(self.declare_parameter("split_duration_s", 0.0).value)
                                  * 1e9))
        if discovery_s <= 0.0:
            raise ConfigError(f"discovery_period_s must be > 0, got {discovery_s}")
        if self.queue_depth < 1:
            raise ConfigError(f"queue_depth must be >= 1, got {self.queue_depth}")
        try:
            self.writer_config = WriterConfig(**config_values)
        except RecordingError as exc:
            raise ConfigError(f"recorder output: {exc}") from exc
        self.writer: SessionWriter | None = None
        self.received: dict[str, int] = {}
        self.failure = ""
        self._queue: deque[tuple[Any, ...]] = deque()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._accepting = True
        self._subscribed: set[str] = set()
        self._skipped: set[str] = set()
        self._raw_subscriptions: dict[str, Any] = {}
        self._handlers: dict[str, Any] = {}
        self._draining = False
        self._awaiting_channel: dict[str, SessionTopic] = {}
        """Session topics subscribed before a publisher showed up: no channel written yet."""
        self._thread = threading.Thread(target=self._write_loop, name="mcap-writer")
        self._discovery_s = discovery_s

    def start(self) -> None:
        """Open the file and start recording; run_node calls this once the parameters are
        accepted, so a refused start (a bad executor, strict_parameters) writes no file."""
        try:
            self.writer = SessionWriter(self.output, self.writer_config)
        except RecordingError as exc:
            raise ConfigError(f"recorder output: {exc}") from exc
        self._thread.start()
        self.create_timer(self._discovery_s, self._discover)
        self.create_timer(0.2, self._check_failure)
        self._subscribe_session_topics()
        self._discover()
        which = ", ".join(self.topics) if self.topics else "every topic"
        self.get_logger().info(f"recording {which} into {self.output}")

    # ------------------------------------------------------------------------------ discovery
    def _wanted(self, topic: str) -> bool:
        if self.topics:
            return topic in self.topics
        return topic not in self.exclude

    def _subscribe_session_topics(self) -> None:
        """Subscribe the session's topics now, with the reliability their publishers offer: a
        publisher that comes later is matched on discovery. Each channel is written once its
        publishers show up (or its first message comes), with the QoS they offer."""
        early = []
        for entry in SESSION_TOPICS:
            if not self._wanted(entry.topic):
                continue
            reliable = entry.offered_qos.reliability == ReliabilityPolicy.RELIABLE
            self._awaiting_channel[entry.topic] = entry
            self._subscribed.add(entry.topic)
            self._raw_subscriptions[entry.topic] = self.create_subscription(
                message_class(entry.type_name), entry.topic, self._on_message(entry.topic),
                self._reader_qos(reliable, latched=False), raw=True)
            early.append(entry.topic)
        if early:
            self.get_logger().info("subscribed before their publishers: " + ", ".join(early))

    def _reader_qos(self, reliable: bool, latched: bool) -> QoSProfile:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.queue_depth,
                          reliability=ReliabilityPolicy.RELIABLE if reliable
                          else ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                          else DurabilityPolicy.VOLATILE)

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._awaiting_channel:
                self._adopt(topic)
                continue
            if topic in self._subscribed or topic in self._skipped or not self._wanted(topic):
                continue
            if len(types) != 1:
                self.get_logger().warn(f"topic {topic} has several types {types}: not recorded")
                self._skipped.add(topic)
                continue
            self._subscribe(topic, types[0])

    def _adopt(self, topic: str) -> None:
        """A session topic subscribed early: once publishers show up, write its channel with
        what they offer. Publishers of another type, or of a QoS other than the early
        subscription's (another reliability; latched, which a volatile reader gets no history
        of) get a subscription as any discovered topic gets, logged."""
        entry = self._awaiting_channel[topic]
        publishers = self.get_publishers_info_by_topic(topic)
        if not publishers:
            return
        types = sorted({p.topic_type for p in publishers})
        early_reliable = entry.offered_qos.reliability == ReliabilityPolicy.RELIABLE
        reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                       for p in publishers)
        latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                      for p in publishers)
        if types == [entry.type_name] and reliable == early_reliable and not latched:
            self._add_channel(topic, entry.type_name, publishers)
            return
        self.get_logger().warn(
            f"topic {topic}: its publishers offer {types} "
            f"{[str(p.qos_profile.reliability.name).lower() for p in publishers]}, the session "
            f"expects [{entry.type_name}] {str(entry.offered_qos.reliability.name).lower()}: "
            "subscribed again to match them")
        del self._awaiting_channel[topic]
        self.destroy_subscription(self._raw_subscriptions.pop(topic))
        self._subscribed.discard(topic)
        if len(types) != 1:
            self.get_logger().warn(f"topic {topic} has several types {types}: not recorded")
            self._skipped.add(topic)
            return
        self._subscribe(topic, types[0])

    def _subscribe(self, topic: str, type_name: str) -> None:
        try:
            cls = message_class(type_name)
        except (ImportError, AttributeError, ValueError) as exc:
            self.get_logger().error(f"topic {topic}: no Python type support for {type_name} "
                                    f"({exc}); not recorded")
            self._skipped.add(topic)
            return
        publishers = self.get_publishers_info_by_topic(topic)
        if not publishers:
            return  # a subscriber only; try again when a publisher appears
        profiles = [p.qos_profile for p in publishers]
        reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
        latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
        self._add_channel(topic, type_name, publishers)
        self._subscribed.add(topic)
        self._raw_subscriptions[topic] = self.create_subscription(
            cls, topic, self._on_message(topic), self._reader_qos(reliable, latched), raw=True)

    def _add_channel(self, topic: str, type_name: str, publishers: list[Any]) -> None:
        """Queue the channel of `topic` for the writer, with its publishers' offered QoS (the
        session table's when none is known yet: a first message before the graph shows its
        publisher)."""
        self._awaiting_channel.pop(topic, None)
        if publishers:
            offered = [offered_qos(p.qos_profile) for p in publishers]
            type_hash = str(getattr(publishers[0], "topic_type_hash", "") or "")
        else:
            offered = [offered_qos(entry.offered_qos)
                       for entry in SESSION_TOPICS if entry.topic == topic]
            type_hash = ""
        spec = ChannelSpec(topic, type_name, offered_qos_yaml(offered),
                           type_hash if type_hash.startswith("RIHS") else "")
        self._queue.append(("channel", spec))
        self.received.setdefault(topic, 0)
        reliable = all(q.reliability == "reliable" for q in offered)
        self.get_logger().info(f"recording {topic} [{type_name}], "
                               f"{'reliable' if reliable else 'best effort'}")

    def _on_message(self, topic: str) -> Any:
        """The subscription callback of `topic`: its message, then a batch pass."""
        queue = self._queue
        received = self.received

        def record(data: bytes, info: dict[str, int]) -> None:
            if not self._accepting:
                return
            if topic in self._awaiting_channel:  # before the next look at the graph
                entry = self._awaiting_channel[topic]
                self._add_channel(topic, entry.type_name,
                                  self.get_publishers_info_by_topic(topic))
            received[topic] += 1
            queue.append(("msg", topic, int(info.get("received_timestamp") or time.time_ns()),
                          int(info.get("source_timestamp") or 0), data))

        def on_message(data: bytes, info: dict[str, int]) -> None:
            started = time.monotonic()
            record(data, info)
            self._take_batch()
            rest = BATCH_PERIOD_S - (time.monotonic() - started)
            if rest > 0.0 and not self._draining:
                time.sleep(rest)  # DDS queues meanwhile: the next pass takes them together

        self._handlers[topic] = record
        return on_message

    def _take_batch(self) -> None:
        """Every message the subscriptions hold now, oldest first per topic (BATCH_PERIOD_S)."""
        for topic, sub in list(self._raw_subscriptions.items()):
            record = self._handlers[topic]
            with sub.handle:
                for _ in range(self.queue_depth):
                    taken = sub.handle.take_message(sub.msg_type, sub.raw)
                    if taken is None:
                        break
                    record(*taken)

    # ------------------------------------------------------------------------------ writing
    def _write_loop(self) -> None:
        writer = self.writer
        assert writer is not None, "the writer thread starts after the file is open"
        queue = self._queue
        while True:
            if not queue:
                if self._stop.is_set():
                    return
                self._wake.wait(0.05)
                if not self.failure:
                    try:
                        writer.flush(time.time_ns(), force=False)
                    except RecordingError as exc:
                        self._fail(exc)
                continue
            item = queue.popleft()
            if self.failure:
                continue
            try:
                if item[0] == "channel":
                    writer.add_channel(item[1])
                else:
                    _, topic, log_ns, pub_ns, data = item
                    if topic in writer.written:
                        writer.write(topic, log_ns, pub_ns or log_ns, data)
            except DiskFullError as exc:
                self._fail(exc)
            except RecordingError as exc:
                if item[0] == "channel":
                    self.get_logger().error(f"topic {item[1].topic}: {exc}; not recorded")
                else:
                    self._fail(exc)

    def _fail(self, exc: Exception) -> None:
        self.failure = str(exc)
        self._accepting = False
        if self.writer is not None:
            self.writer.abandon()

    def _check_failure(self) -> None:
        if self.failure:
            self.get_logger().error(f"recording stopped: {self.failure}")
            rclpy.try_shutdown()

    def _drain(self) -> None:
        """Take what DDS already delivered to the subscriptions (a stop must not drop it): take
        until the readers' histories are empty (DRAIN_EMPTY_SPINS zero-timeout spins in a row
        took nothing) and no message came for DRAIN_QUIET_S; at most DRAIN_MAX_S. The empty
        histories make the drain independent of how much CPU this process gets: a recorder
        starved for longer than the quiet time still takes everything delivered."""
        kind = (self.get_parameter(EXECUTOR_PARAMETER).value
                if self.has_parameter(EXECUTOR_PARAMETER) else MESSAGE_INFO_EXECUTORS[0])
        executor = make_executor(str(kind))  # the kind the node spun
        self._draining = True
        try:
            executor.add_node(self)
            started = last = time.monotonic()
            count = sum(self.received.values())
            empty_spins = 0
            while time.monotonic() - started < DRAIN_MAX_S:
                executor.spin_once(timeout_sec=0.0)
                now_count = sum(self.received.values())
                if now_count != count:
                    count, last, empty_spins = now_count, time.monotonic(), 0
                    continue
                empty_spins += 1
                if empty_spins >= DRAIN_EMPTY_SPINS:
                    if time.monotonic() - last >= DRAIN_QUIET_S:
                        break
                    executor.spin_once(timeout_sec=DRAIN_QUIET_S / 4)  # wait for late ones
        finally:
            executor.shutdown(timeout_sec=1.0)

    def close(self) -> None:
        """Finish the file: take what was delivered, stop taking messages, write what is
        queued, write the summary. A recorder refused before start() has no file to finish."""
        if self.writer is None:
            return
        try:
            self._drain()
        except Exception as exc:  # the context may already be down (a crash, a second signal)
            self.get_logger().warning(f"could not take the last delivered messages: {exc}")
        self._accepting = False
        self._stop.set()
        self._wake.set()
        self._thread.join(30.0)
        written = dict(self.writer.written)
        lines = [f"  {t}: received {self.received.get(t, 0)}, written {written.get(t, 0)}"
                 for t in sorted(self.received)]
        counts = {f"received:{t}": str(self.received.get(t, 0)) for t in self.received}
        counts.update({f"written:{t}": str(n) for t, n in written.items()})
        if self.failure:
            files = self.writer.abandon()
            self.get_logger().error(f"recording stopped early: {self.failure}")
        else:
            try:
                files = self.writer.close({"exucobot_recorder": counts})
            except RecordingError as exc:
                self.failure = str(exc)
                files = self.writer.abandon()
        lost = sum(self.received.values()) - sum(written.values())
        summary = (f"recorded {sum(written.values())} messages on {len(written)} topics into "
                   f"{', '.join(str(f) for f in files)}; lost {lost}\n" + "\n".join(lines))
        print(f"[recorder] {summary}", file=sys.stderr, flush=True)


def main(args: list[str] | None = None) -> int:
    nodes: list[Recorder] = []

    def make() -> Recorder:
        nodes.append(Recorder())
        return nodes[0]

    # the recorder needs each message's info (its log and publish times)
    rc = run_node(make, args, default_executor=MESSAGE_INFO_EXECUTORS[0],
                  executors=MESSAGE_INFO_EXECUTORS)
    if rc == 0 and nodes and nodes[0].failure:
        return 1
    return rc


if __name__ == "__main__":
    sys.exit(main())
