"""exuCobot bridge: the MBS node, the robot bridge and their ROS-free cores.

Data flow (one sub-package each):
  model/             Exudyn model interface (load, UIP force, step-wise solver, state)
  bundled_models/    the models shipped with the package (pendulum, mass-spring-damper, chain)
  simulation/        mbs_sim's core: session gating and schedule, real-time pacing
  frames/            UIP <-> robot base frame mapping                      -> reference samples
  trajectory/        jitter buffer -> quintic interpolation -> limit guard (the 1 kHz core)
  loop/              the 1 kHz control loop process and its shared-memory channels
  shared_memory/     SPSC ring and seqlock slot under those channels
  robot/             robot backends (mock Panda, fr3 via pylibfranka, panda via panda-py)
  kinematics/        Pinocchio Panda model (FK, Jacobian, joint-space checks)
  effort/            measured wrench -> filtered load on the model
  recording/, report/, analysis/   MCAP recording and replay, the report, tracking analysis
  nodes/             thin rclpy nodes (with harness/, the only places that import rclpy)
  harness/           runs the system for tests, benchmarks and the demo (not used by nodes)
"""
