# Parameters of the executor node (ros2 run certgrasp_ros executor --ros-args --params-file <this>).
certgrasp_executor:
  ros__parameters:
    stream_rate_hz: 250.0          # EGM rate
    joint_state_timeout_s: 1.0     # refuse to start without a full joint state this recent (MoveIt)
    state_timeout_cycles: 5        # watchdog: no new joint state for 5 periods (20 ms at 250 Hz) aborts
    stalled_state_cycles: 25       # abort when the state is frozen while the reference moved away ...
    stalled_motion: 0.002          # ... by more than this (rad), for stalled_state_cycles periods; 0 cycles = off
    goal_tolerance: 0.01           # succeeded only within this of the end point (rad, m); 0 = not checked
    stopped_velocity_tolerance: 0.01  # ... and slower than this (rad/s), as joint_trajectory_controller
    goal_time: 0.5                 # abort when the goal is not reached this long after the last point; 0 = no limit
    allowed_start_tolerance: 0.01  # rad, MoveIt's default; 0 disables
    duration_factor: 1.1           # abort if execution > duration x factor + margin
    duration_margin_s: 0.5
    require_certificate: true      # execute only with a certified certificate of the same stamp naming it (sha256)
    require_object_in_q0: true     # with an /object_in_q0 publisher: start only on its latest verdict "inside" (after the certificate)
    object_verdict_max_age_s: 10.0 # refuse an older verdict (s); 0: any age
    hold_stream: true              # keep streaming the held reference after end/abort/cancel
    busy_wait_s: 0.0002            # spin this long before each deadline (jitter vs CPU)
    realtime_priority: 50          # SCHED_FIFO for the stream, as ros2_control tries (warns if not permitted); 0 = off
    status_rate_hz: 10.0
    robot_description: ""          # URDF with joint limits ("" = shipped urdf/yumi.urdf)
