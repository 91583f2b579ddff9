"""demo_probe: two real nodes exchanging ReferenceSample over DDS, measuring round-trip latency.

`role:=echo` republishes every ReferenceSample from /demo/ping on /demo/pong; `role:=probe`
publishes /demo/ping at `rate_hz` for `duration_s`, then prints sent/received and latency stats.
(The smoke test of the embedded runtime; `make demo` runs the full loop once it exists.)
"""

from __future__ import annotations

import statistics
import sys
import time

import rclpy
from rclpy.node import Node

from exucobot_bridge.nodes.node_main import run_node
from exucobot_interfaces.msg import ReferenceSample


class DemoProbe(Node):
    def __init__(self) -> None:
        super().__init__("demo_probe")
        self.role = self.declare_parameter("role", "probe").value
        if self.role not in ("probe", "echo"):
            raise ValueError(f"parameter role={self.role!r}; choose one of: probe, echo")
        self.rate_hz = float(self.declare_parameter("rate_hz", 100.0).value)
        self.duration_s = float(self.declare_parameter("duration_s", 3.0).value)
        self.latencies_s: list[float] = []
        self.sent = 0
        if self.role == "echo":
            pub = self.create_publisher(ReferenceSample, "/demo/pong", 10)
            self.create_subscription(ReferenceSample, "/demo/ping", pub.publish, 10)
        else:
            self.ping = self.create_publisher(ReferenceSample, "/demo/ping", 10)
            self.create_subscription(ReferenceSample, "/demo/pong", self.on_pong, 10)

    def on_pong(self, msg: ReferenceSample) -> None:
        self.latencies_s.append(time.monotonic() - msg.sim_time)

    def run_probe(self) -> int:
        deadline = time.monotonic() + 10.0
        while self.ping.get_subscription_count() == 0 and time.monotonic() < deadline:
            rclpy.spin_once(self, timeout_sec=0.05)
        time.sleep(0.5)  # let the echo's publisher be matched too
        period_s, end = 1.0 / self.rate_hz, time.monotonic() + self.duration_s
        next_s = time.monotonic()
        while time.monotonic() < end:
            msg = ReferenceSample(sequence=self.sent, sim_time=time.monotonic(), duration=period_s)
            self.ping.publish(msg)
            self.sent += 1
            next_s += period_s
            while time.monotonic() < next_s:
                rclpy.spin_once(self, timeout_sec=max(0.0, next_s - time.monotonic()))
        settle = time.monotonic() + 0.5
        while time.monotonic() < settle:
            rclpy.spin_once(self, timeout_sec=0.05)
        lat_ms = sorted(1e3 * x for x in self.latencies_s)
        print(f"demo_probe: sent {self.sent} ReferenceSample at {self.rate_hz:.0f} Hz, "
              f"received {len(lat_ms)} back")
        if lat_ms:
            p99 = lat_ms[min(len(lat_ms) - 1, int(0.99 * len(lat_ms)))]
            print(f"demo_probe: round trip median {statistics.median(lat_ms):.3f} ms, "
                  f"p99 {p99:.3f} ms, max {lat_ms[-1]:.3f} ms")
        return 0 if lat_ms else 1


def main() -> int:
    if "role:=probe" not in sys.argv:
        return run_node(DemoProbe)
    rclpy.init(args=sys.argv)
    node = DemoProbe()
    try:
        return node.run_probe()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
