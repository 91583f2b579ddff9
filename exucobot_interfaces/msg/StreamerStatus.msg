# What the 1 kHz streaming loop of franka_bridge reports (decimated, e.g. 10-50 Hz).
std_msgs/Header header

# playout state of the trajectory core: WAITING_FOR_FILL, PLAYING, HOLDING, RAMPING_DOWN, STOPPED
string state
# samples currently buffered [1]
uint32 buffer_fill
# buffer fill the playout regulates towards [1]
uint32 buffer_target
# buffer ran empty while playing (counted per episode) [1]
uint64 underruns
# samples that arrived after their sequence was already played [1]
uint64 late_samples
# samples received twice [1]
uint64 duplicate_samples
# samples dropped because the buffer was full (oldest first) [1]
uint64 dropped_samples
# samples skipped by lag recovery: the fill stayed above target (the robot's clock fell behind
# the sender's, or a burst arrived), so the oldest excess was skipped with a blend [1]
uint64 skipped_samples
# samples rejected by validation (NaN, bad duration, outside workspace, infeasible jump) [1]
uint64 rejected_samples
# reason of the last rejection, empty if none
string last_reject_reason
# largest gap between two reference samples arriving at the node in the report window [s]
# (what DDS and the node's executor delivered; a gap beyond the buffer's time is an underrun)
float64 reference_arrival_gap_max
# distance between reference and measured end-effector position [m]
float64 drift
# commands changed by the limit guard [1]
uint64 limit_clamps
# times the command left a reference the robot's limits could not follow and came back onto
# it (over-limit episodes over so far) [1]
uint64 tracking_episodes
# the farthest the commanded position went from the samples' path (the model's) in any
# over-limit episode, the running one included [m]
float64 farthest_off_reference
# playout time scale applied by the clock-skew regulation [1] (1.0 = none)
float64 skew_factor

# loop period statistics over the last report window [s]
float64 loop_period_mean
float64 loop_period_p99
float64 loop_period_max
# ticks in the window that took longer than 1.5 periods [1]
uint64 loop_overruns
# the window's loop periods as a histogram: bin i counts periods in
# [i, i+1) * loop_period_histogram_bin_s; the last bin also counts everything longer
float64 loop_period_histogram_bin_s
uint32[] loop_period_histogram

# robot mode as the backend reports it (e.g. "move", "idle", "reflex", "user_stopped")
string robot_mode
# libfranka's control_command_success_rate [1], 1.0 on the mock
float64 command_success_rate
# name and text of the last robot error, empty if none
string last_error
