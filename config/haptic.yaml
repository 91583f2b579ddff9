# The haptic loop on one machine: mbs_sim (pendulum) + franka_bridge (mock Panda).
# Use with: <executable> --ros-args --params-file config/haptic.yaml
franka_bridge:
  ros__parameters:
    backend: mock            # mock | panda (panda-py, libfranka 0.9.2) | fr3 (pylibfranka)
    # robot: panda           # the mock's limit profile (panda | fr3); panda/fr3 backends use their own
    base_frame: panda_link0
    pose_rate_hz: 100.0      # PoseStamped
    joint_state_rate_hz: 50.0
    wrench_rate_hz: 250.0    # WrenchStamped; franka_ros used 30 Hz, which adds up to 33 ms force delay
    twist_rate_hz: 50.0
    status_rate_hz: 10.0
    auto_recover: false
    streamer:
      target_fill: 4          # 20 ms at 200 Hz; 3 (the thesis value) underran under load here
      hold_timeout_s: 0.05
      resume_policy: catch_up
      drift_policy: reference
      interpolation: quintic
      blend_fraction: 0.5     # share of the envelope a catch-up blend may add (start, resume, skip)
      skip_window_s: 0.15     # lag recovery: skip a fill excess persisting this long (0 = never)
      skip_threshold: 1.0     # samples of persistent excess above target - 1 before skipping
    franka:                  # the panda and fr3 backends
      robot_ip: ""           # the robot's FCI address (or the one franky-sim prints)
      realtime_config: enforce   # ignore: standard kernel (franky-sim; a robot at your own risk)
      collision_force_threshold_n: 40.0    # thesis §6.3: twice franka_ros's 20 N
      collision_torque_threshold_nm: 50.0  # twice franka_ros's 25 N·m
      simulated_user_wrench: false         # true only for franky-sim (it estimates no wrench)
    mock:
      collision_force_threshold_n: 40.0
      collision_torque_threshold_nm: 50.0
      max_consecutive_misses: 0  # missed periods in a row that abort (0 = off; a robot: ~20)
      seed: 0

mbs_sim:
  ros__parameters:
    model: pendulum          # bundled name, dotted module or path to a .py model
    sample_rate_hz: 200.0    # measured delays in BENCHMARKS.md (30 Hz + fill 3 = 108 ms, thesis 115)
    state_rate_hz: 60.0
    base_frame: panda_link0
    locked_axes: []          # e.g. ["x"] to reproduce the thesis's planar pendulum
    effort:
      calibration_samples: 250  # 1 s at 250 Hz, robot untouched
      safety_factor: 10.0
      max_force_n: 40.0
