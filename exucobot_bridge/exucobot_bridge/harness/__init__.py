"""Harnesses that run the system for tests, benchmarks and the demo; not used by the nodes.

* ``system_sim`` (with ``scenario``, ``transport``) — the whole loop in simulated time, one
  process, deterministic; ``scenario_cli`` runs one from the command line.
* ``session`` / ``processes`` — real nodes as processes over Fast DDS, observed from Python
  (uses rclpy).
* ``franky_sim_server`` — franky-sim, the libfranka-protocol FR3 simulator, as a process
  (realtime, or lockstep: one step per command); ``fr3_lockstep`` — the real fr3 backend on it,
  on robot time.
"""
