# Parameters of the mock hardware node (ros2 run certgrasp_ros mock_hardware --ros-args --params-file <this>).
certgrasp_mock_hardware:
  ros__parameters:
    mode: mirror                         # mirror | twin | playback
    publish_rate_hz: 250.0
    # joint_names: [...]                 # unset: adopt the trajectory's / first command's names
    # initial_positions: [...]           # per joint_names entry (rad)
    initial_from_trajectory: true        # seed unknown joints from the latched trajectory start
    position_state_following_offset: 0.0
    disable_commands: false              # true: stop following (emulates a lost connection)
    bag: ""                              # playback: rosbag2 directory with recorded joint states
    bag_state_topic: /joint_states
    bag_command_topic: /yumi/joint_command
    divergence_rate_hz: 2.0
    realtime_priority: 40                # SCHED_FIFO of the state stream (0 = normal scheduling)
    # twin mode: the object on the table, pushed by the fingers at the streamed joints
    robot_config: yumi                   # URDF and fingers that push the object
    object: ""                           # "" = the object the latched certificate names
    friction: 0.0                        # finger-object friction (0 = frictionless, as the paper)
    object_pose: [0.0, 0.0, 0.0]         # first pose (x m, y m, theta rad), grasp frame
    camera_rate_hz: 2.0                  # camera frames/s while the arms rest (0 = no camera)
