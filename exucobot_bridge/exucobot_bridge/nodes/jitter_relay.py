"""jitter_relay: republishes ReferenceSample with a random network-like delay (for benchmarks).

The kernel here has no netem, so delay is injected by this relay between mbs_sim and the bridge:
each sample is held for a delay drawn from a normal distribution (delay_mean_ms, delay_std_ms)
clipped to [0, delay_max_ms]; `in_order` keeps the order (a sample never overtakes the one
before it, as over one TCP/DDS reliable stream). Defaults: the thesis's measured network jitter.
"""

from __future__ import annotations

import heapq
import threading
import time

import numpy as np
from rclpy.node import Node

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.nodes.node_main import run_node
from exucobot_bridge.nodes.session_topics import REFERENCE_QOS
from exucobot_interfaces.msg import ReferenceSample


class JitterRelay(Node):
    def __init__(self) -> None:
        super().__init__("jitter_relay")
        self.mean_s = float(self.declare_parameter("delay_mean_ms", 10.0).value) * 1e-3
        self.std_s = float(self.declare_parameter("delay_std_ms", 8.0).value) * 1e-3
        self.max_s = float(self.declare_parameter("delay_max_ms", 71.0).value) * 1e-3
        self.in_order = bool(self.declare_parameter("in_order", True).value)
        seed = int(self.declare_parameter("seed", 0).value)
        if not (0.0 <= self.mean_s <= self.max_s and self.std_s >= 0.0):
            raise ConfigError("parameters need 0 <= delay_mean_ms <= delay_max_ms and "
                              "delay_std_ms >= 0")
        self.rng = np.random.default_rng(seed)
        self.pub = self.create_publisher(ReferenceSample, "/exucobot/reference_delayed",
                                         REFERENCE_QOS)
        self.create_subscription(ReferenceSample, "/exucobot/reference", self._on_sample,
                                 REFERENCE_QOS)
        self._queue: list[tuple[float, int, ReferenceSample]] = []
        self._last_release = 0.0
        self._count = 0
        self._cv = threading.Condition()
        self._running = True
        self._thread = threading.Thread(target=self._release_loop, daemon=True)
        self._thread.start()

    def _on_sample(self, msg: ReferenceSample) -> None:
        delay = float(np.clip(self.rng.normal(self.mean_s, self.std_s), 0.0, self.max_s))
        release = time.monotonic() + delay
        with self._cv:
            if self.in_order:
                release = max(release, self._last_release)
                self._last_release = release
            self._count += 1
            heapq.heappush(self._queue, (release, self._count, msg))
            self._cv.notify()

    def _release_loop(self) -> None:
        while True:
            with self._cv:
                while self._running and not self._queue:
                    self._cv.wait()
                if not self._running:
                    return
                release, _, msg = self._queue[0]
                wait = release - time.monotonic()
                if wait > 0:
                    self._cv.wait(wait)
                    continue
                heapq.heappop(self._queue)
            self.pub.publish(msg)

    def close(self) -> None:
        with self._cv:
            self._running = False
            self._cv.notify()
        self._thread.join(1.0)


def main() -> int:
    return run_node(JitterRelay)


if __name__ == "__main__":
    raise SystemExit(main())
