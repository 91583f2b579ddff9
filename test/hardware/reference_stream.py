"""A scripted reference stream: ReferenceSample at 200 Hz on /exucobot/reference from a thread."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from exucobot_bridge.nodes import conversions as conv
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_interfaces.msg import ReferenceSample as ReferenceSampleMsg

PERIOD_S = 0.005


class ReferenceStream:
    """Publishes start + offset(t_s) (position; velocity by central difference) until `stop()`
    or until offset returns None. Start the offset at rest (zero velocity): the streamer's
    first segment is a catch-up from rest, and a moving first sample makes it long enough to
    overflow the jitter buffer (reported with issue #5).
    `sent`: (sim time s, wall time s, position (3,)) per sample."""

    def __init__(self, node: Node, start_base_m: np.ndarray,
                 offset: Callable[[float], np.ndarray | None]) -> None:
        self._pub = node.create_publisher(
            ReferenceSampleMsg, "/exucobot/reference",
            QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.start = np.asarray(start_base_m, dtype=float)
        self.offset = offset
        self.sent: list[tuple[float, float, np.ndarray]] = []
        deadline = time.monotonic() + 30.0  # DDS discovery of a new publisher takes a while
        while self._pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise AssertionError("no subscriber discovered /exucobot/reference in 30 s")
            time.sleep(0.05)
        time.sleep(0.2)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        k = 0
        t0 = time.monotonic()
        while not self._stop.is_set():
            t = (k + 1) * PERIOD_S
            d = self.offset(t)
            if d is None:
                break
            before, after = self.offset(t - 1e-3), self.offset(t + 1e-3)
            v = (np.asarray(after) - np.asarray(before)) / 2e-3 if before is not None \
                and after is not None else np.zeros(3)
            p = self.start + np.asarray(d)
            sample = ReferenceSample.from_arrays(k, t, PERIOD_S, time.time_ns(), p, v)
            self._pub.publish(conv.reference_to_msg(sample, "panda_link0"))
            self.sent.append((t, time.time(), p))
            k += 1
            delay = t0 + k * PERIOD_S - time.monotonic()
            if delay > 0:
                time.sleep(delay)

    @property
    def done(self) -> bool:
        return not self._thread.is_alive()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
