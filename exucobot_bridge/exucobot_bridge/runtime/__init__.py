"""Running the system from Python: start executables as processes, observe topics (demo, tests,
benchmarks). Not a core module: it uses rclpy."""
