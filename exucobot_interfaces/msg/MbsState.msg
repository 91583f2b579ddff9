# The state of the multibody simulation, for the VR mirror (replaces the thesis's length-prefixed
# Float64MultiArray). The arrays are Exudyn's systemData coordinate vectors, in Exudyn's order;
# a mirror built from the same model module applies them unchanged.

# stamp: wall-clock time at publish; frame_id: MBS world frame (e.g. "mbs")
std_msgs/Header header
# simulation time [s]
float64 sim_time
# integration step counter since the simulation started
uint64 step
# the simulation run, as ReferenceSample.stream: another value is a restarted or a second
# simulation; 0 = not given (the mirror then judges the step alone)
uint64 stream
# which model produced the state: the model module and its parameters, e.g.
# "pendulum length_m=0.5"; a mirror refuses states of another model (exucobot_bridge.model.signature)
string model
# second-order coordinates [m, rad, model units]
float64[] ode2
# their time derivatives [m/s, rad/s]
float64[] ode2_t
# first-order coordinates
float64[] ode1
# algebraic coordinates (Lagrange multipliers)
float64[] algebraic
# data coordinates (Exudyn data variables, e.g. contact states)
float64[] data
