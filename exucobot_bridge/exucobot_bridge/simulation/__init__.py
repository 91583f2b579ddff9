"""mbs_sim's core: the simulation session (start gating, pause and re-synchronisation, sample
and state schedule) and its real-time pacing, with time passed in. ROS-free."""
