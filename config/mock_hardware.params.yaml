# Parameters of the mock hardware node (ros2 run certgrasp_ros mock_hardware --ros-args --params-file <this>).
certgrasp_mock_hardware:
  ros__parameters:
    mode: mirror                         # mirror | playback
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
