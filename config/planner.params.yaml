# Parameters of the planner node (ros2 run certgrasp_ros planner --ros-args --params-file <this>).
# All can also be set at run time (ros2 param set /certgrasp_planner <name> <value>);
# bad values are rejected with a reason and the node keeps running.
certgrasp_planner:
  ros__parameters:
    object: square               # benchmark name, object file, or file#name
    goal_x: 0.0                  # m, goal of the object in the grasp frame
    goal_y: 0.0                  # m
    goal_yaw: 0.0                # rad
    use_detected_pose: false     # true: goal from the latest /object_pose
    detected_pose_timeout_s: 5.0
    steps: 5                     # time steps N_T of the finger trajectory
    theta_range_deg: 0.0         # requested rotational range of Q0 (+-deg); 0: the widest of
                                 # 22.5, 17.5, 12.5, 7.5 that certifies (each with time_limit_s)
    q0_box: ""                   # "x1,x2,y1,y2,th1,th2" (m, deg): poses Q0 must hold; "" none
    solver: highs                # highs | gurobi | bonmin
    time_limit_s: 60.0           # planner time limit per call
    time_limit_grace_s: 30.0     # extra for verification + IK before the call is ended
    output_dir: out/plans
    plan_file: ""                # precomputed plan (re-verified before it is published)
    robot: yumi                  # read-only: config/<robot>.yaml
