# One reference sampling point of the user interaction point (UIP), thesis §3.4.1.
# The robot reaches this sample from the previous one in `duration` seconds of simulation time.
# All vectors are expressed in the robot base frame named by header.frame_id.

# stamp: wall-clock time at publish; frame_id: robot base frame (e.g. "fr3_link0" / "panda_link0")
std_msgs/Header header
# strictly increasing per publisher; gaps mean lost samples, repeats are duplicates
uint64 sequence
# one run of the publishing simulation: drawn at random (non-zero) when it starts, the same on
# every sample of the run; another value is another stream (a restarted or a second
# simulation); 0 = not given (the receiver then judges the sequence alone)
uint64 stream
# simulation time of this sample [s]
float64 sim_time
# time to reach this sample from the previous one [s] (simulation time), > 0
float64 duration
# UIP position [m]
geometry_msgs/Vector3 position
# UIP velocity [m/s]
geometry_msgs/Vector3 velocity
# UIP acceleration [m/s^2]
geometry_msgs/Vector3 acceleration
# UIP jerk [m/s^3] (0 if the model does not provide it)
geometry_msgs/Vector3 jerk
