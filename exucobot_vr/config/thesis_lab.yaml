# vr_sync for the thesis lab (Institute of Mechatronics, Innsbruck; thesis §4.3, §6.1.3).
# Copy and edit for another lab:  vr_sync --ros-args --params-file <this file>
# Frames: vr = SteamVR standing universe (y up); robotbase = panda_link0 (z up);
# room = rotation_room_vr @ (p_vr - vr_position_correction_m) (z up), where room and view live.
vr_sync:
  ros__parameters:
    model: pendulum              # the same model module and model_params as mbs_sim
    model_params: []
    state_rate_hz: 60.0          # mbs_sim's state_rate_hz (sets the requested deadline)
    deadline_periods: 3.0        # deadline = 3 / 60 Hz = 50 ms (mbs_sim offers 2 periods)
    liveliness_lease_s: 1.0      # >= the 0.5 s mbs_sim offers; stale after this without states
    apply_on_arrival: true       # show a state when it arrives (false: at the next frame tick)
    ee_source: pose              # pose (/franka/ee_pose) | joint_states (Pinocchio FK) | none
    render: true
    tracking:
      hhc_position_vr_m: [1.38436, 0.833307, 0.326828]   # HHC_POS_IN_VR_FRAME (locateVrDevices)
      hhc_to_robot_base_vr_m: [0.86, -0.045, -0.43]     # HHC_TO_ROBOT_BASE, VR axes, by hand
      vr_position_correction_m: [0.0, -0.25, 0.0]       # VR_POS_CORRECTION, empirical
      hand_model_offset_m: [0.02, 0.06, 0.0]            # HAND_MODEL_OFFSET, tracker frame
      # R_vr_robotbase, row-major: the original's axis remap of the EE position
      # (x_vr = -x_base, y_vr = z_base, z_vr = y_base)
      rotation_vr_robotbase: [-1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0]
      # the thesis model rotation RotZ(pi) @ RotX(pi/2) (setRotationMatrix), room/view frame
      rotation_room_vr: [-1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0]
      vr_fps: 60.0                                      # VR_FPS
    room:
      show: true
      floor_room_m: [-3.24436, 1.0, -1.043172, 2.0, 0.0]  # x_min x_max y_min y_max z
      wall_height_m: 3.0
      # per table: corner x y z, size x y z, top thickness, leg thickness (m)
      tables_room_m: [-2.54436, -0.503172, 0.008307, 1.2, 0.8, 0.78, 0.1, 0.08,
                      -1.34436, -1.043172, 0.008307, 2.0, 1.0, 0.72, 0.025, 0.045]
    devices:
      source: auto               # openvr when SteamVR runs, else the static poses below
      hhc_serial: ""             # e.g. LHR-XXXXXXXX: use the live HHC position instead of the constant
      hand_tracker_serial: ""    # e.g. LHR-YYYYYYYY: the tracker on the hand (never "the first found")
      static_serials: []
      static_poses: []           # 7 per serial: x y z (VR, m), quaternion x y z w
      replay_file: ""            # devices.source: replay -> MCAP of PoseStamped on /vr/device/<serial>
    web:                         # the headset view: a WebXR page served by vr_sync (README)
      enable: false
      host: 127.0.0.1            # loopback; a headset on the LAN: this PC's address on the link
      port: 8765
      https: false               # true off loopback (WebXR needs a secure context)
      certificate_dir: ""        # "" = ~/.local/state/exucobot/web_tls (generated once)
      allowed_clients: ["127.0.0.0/8", "::1/128"]   # add the headset's network, e.g. 192.168.10.0/24
      registration_file: ""      # "" = ~/.local/state/exucobot/web_registration.json
      max_registration_distance_m: 2.0
      device_topic_prefix: /vr/device/
