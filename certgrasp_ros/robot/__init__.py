"""Robot kinematics for certified grasping: configuration, Pinocchio model, IK, reach regions,
planner constraints and joint trajectories. Plain Python (no ROS); a robot is configuration
(`config/<robot>.yaml` + URDF), so YuMi and Baxter go through the same code."""
