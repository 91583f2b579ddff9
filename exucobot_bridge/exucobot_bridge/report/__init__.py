"""The session report (ROS-free): read a recorded MCAP, compute the metrics, plot, write HTML."""
