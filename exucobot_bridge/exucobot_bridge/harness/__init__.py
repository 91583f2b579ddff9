"""Harnesses that run the system for tests, benchmarks and the demo; not used by the nodes.

* ``closed_loop_sim`` — the whole loop in simulated time, one process (deterministic).
* ``session`` / ``processes`` — real nodes as processes over Fast DDS, observed from Python
  (uses rclpy).
* ``franky_sim_server`` — franky-sim, the libfranka-protocol FR3 simulator, as a process.
"""
