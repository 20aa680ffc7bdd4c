# Parameters of the executor node (ros2 run certgrasp_ros executor --ros-args --params-file <this>).
certgrasp_executor:
  ros__parameters:
    stream_rate_hz: 250.0          # EGM rate
    joint_state_timeout_s: 1.0     # no full joint state for this long = lost (MoveIt, EGM)
    allowed_start_tolerance: 0.01  # rad, MoveIt's default; 0 disables
    duration_factor: 1.1           # abort if execution > duration x factor + margin
    duration_margin_s: 0.5
    require_certificate: true      # execute only with a certified certificate of the same stamp
    hold_stream: true              # keep streaming the held reference after end/abort/cancel
    busy_wait_s: 0.0002            # spin this long before each deadline (jitter vs CPU)
    realtime_priority: 50          # SCHED_FIFO for the stream, as ros2_control tries (warns if not permitted); 0 = off
    status_rate_hz: 10.0
    robot_description: ""          # URDF with joint limits ("" = shipped urdf/yumi.urdf)
