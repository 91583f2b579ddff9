"""ROS-free analysis of recorded runs: delay, tracking error, statistics."""
