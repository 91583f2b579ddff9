"""Recording and replay core (ROS-free): MCAP in rosbag2's `ros2` profile, tolerant reading,
replay timing. The nodes (`recorder`, `effort_replay`) are thin wrappers around it."""
