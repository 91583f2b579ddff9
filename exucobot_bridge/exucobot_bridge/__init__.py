"""exuCobot bridge: the MBS node, the robot bridge and their ROS-free cores.

Data flow (one sub-package each):
  models/ + model/   Exudyn model interface and bundled models  -> reference samples
  trajectory/        jitter buffer -> quintic interpolation -> limit guard (the 1 kHz core)
  kinematics/        Pinocchio Panda model (FK, Jacobian, joint-space checks)
  robot/             robot backends (mock Panda; panda / fr3 in issue #5)
  effort/            measured wrench -> filtered load on the model
  frames/            UIP <-> robot base frame mapping
  nodes/             thin rclpy nodes (the only place that imports rclpy)
"""
