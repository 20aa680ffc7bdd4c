# ABB YuMi (IRB 14000) as certgrasp_ros sees it. SI units: metres, radians, seconds.
# The kinematics code is robot-agnostic; everything YuMi-specific is here and in urdf/yumi.urdf.
robot: yumi
urdf: yumi.urdf                 # urdf/ of this package (or a path, or example-robot-data://...)
base_frame: yumi_base_link      # x forward, y left, z up (REP-103)

# The robot stands on the table: the table surface is the z = 0 plane of yumi_base_link.
table_z: 0.0
# Grasp frame = goal frame of the planar problem (plan waypoints are in it), expressed in
# yumi_base_link. 0.40 m in front of the robot on its mid-plane, where both arms reach with
# vertical fingers; z = table + 3 mm: the free ends of the point fingers (the URDF's
# gripper_*_finger_*_tip links) travel 3 mm above the table surface.
grasp_frame: {xyz: [0.40, 0.0, 0.003], rpy: [0.0, 0.0, 0.0]}

# Thin cylindrical fingers (the paper's point fingers). Must match urdf/yumi.urdf (tested).
finger_radius: 0.004            # plans for this robot must use this radius
finger_length: 0.05             # from the jaw origin to the free end of the cylinder
# Gripper stroke: each jaw travels 0..0.025 m (URDF limits of gripper_X_joint). The cylinder
# axes sit finger_radius outside the jaw origins, so the finger distance (opening) is
# 2 * (q + finger_radius): 0.008 (cylinders touching) to 0.058 m. opening_margin is kept
# away from both ends in the planner's opening range.
opening_margin: 0.001

# Approach from above: the trajectory starts (and retreats) this high above the first (last)
# waypoint; > 0.05 m so the finger ends clear objects up to 5 cm tall. Reach regions are
# sampled at this height too.
approach_height: 0.06

# Joint velocity limits = velocity_scale * URDF limits (a safety scale for open-loop runs).
velocity_scale: 0.25
# ABB EGM streams joint references at 250 Hz.
stream_rate_hz: 250

# Gripper footprint on the plane: the gripper's collision hull (collision: below) seen from
# above, with the finger cylinders at full opening. The planner keeps the two footprints
# hand_clearance (plus a margin of its own) apart along one of hand_separation_deg per
# segment: directions (grasp frame) from the right hand to the left, so the left hand stays
# on the left of the right one and the forearms do not cross over the object. When the
# links of a plan still touch, the range is planned again with the middle direction alone
# (90 deg: the hands side by side).
gripper_footprint: collision
hand_clearance: 0.005
hand_separation_deg: [45.0, 90.0, 135.0]

# Gripper yaw psi (grasp frame, rad) = direction from the gripper's first planner finger to its
# second. The wrist turns: per segment the yaw stays in one sector of +-22.5 deg around one
# of these centres (every 45 deg, so the sectors tile the circle) and may move to the next
# sector at a waypoint. The reach regions are sampled at the centres.
yaw_candidates: [0.0, 0.7853981633974483, 1.5707963267948966, 2.356194490192345,
                 3.141592653589793, -2.356194490192345, -1.5707963267948966,
                 -0.7853981633974483]
yaw_sector_half_width_deg: 22.5

# Finger -> jaw map. Planner fingers are numbered in cyclic order around the object. With a
# 5 cm stroke and objects of about 10 cm, one gripper cannot span the object, so each gripper
# takes two consecutive fingers (as in the authors' reference code: fingers 1-2 on one hand,
# 3-4 on the other): right gripper fingers (0, 1), left gripper fingers (2, 3). Finger i of a
# pair (i, j) is held by the first jaw_tips entry, j by the second.
arms:
  right:
    joints: [yumi_joint_1_r, yumi_joint_2_r, yumi_joint_7_r, yumi_joint_3_r, yumi_joint_4_r,
             yumi_joint_5_r, yumi_joint_6_r]   # kinematic order 1, 2, 7, 3, 4, 5, 6
    gripper_joint: gripper_r_joint              # gripper_r_joint_m mimics it
    gripper_frame: gripper_r_base
    jaw_tips: [gripper_r_finger_r_tip, gripper_r_finger_l_tip]
    planner_fingers: [0, 1]
    finger_direction: [0.0, 0.0, 1.0]           # fingers point along +z of gripper_r_base
    # IK seed and preferred (elbow-out) posture: fingers down at grasp-frame (0, -0.12).
    seed: [1.44, -1.46, -1.42, 0.44, -2.45, 1.33, -2.21]
    preferred: [1.44, -1.46, -1.42, 0.44, -2.45, 1.33, -2.21]
    reach_y: [-0.50, 0.06]                      # stay on the right side (no arm-arm collisions)
  left:
    joints: [yumi_joint_1_l, yumi_joint_2_l, yumi_joint_7_l, yumi_joint_3_l, yumi_joint_4_l,
             yumi_joint_5_l, yumi_joint_6_l]
    gripper_joint: gripper_l_joint
    gripper_frame: gripper_l_base
    jaw_tips: [gripper_l_finger_r_tip, gripper_l_finger_l_tip]
    planner_fingers: [2, 3]
    finger_direction: [0.0, 0.0, 1.0]
    # mirror image of the right arm: (-q1, q2, -q7, q3, -q4, q5, -q6)
    seed: [-1.44, -1.46, 1.42, 0.44, 2.45, 1.33, 2.21]
    preferred: [-1.44, -1.46, 1.42, 0.44, 2.45, 1.33, 2.21]
    reach_y: [-0.06, 0.50]

# Reachability sampling on the grasp plane (grasp frame). The computed regions ship in
# config/reach_yumi.json (keyed by a hash of the URDF and this file's kinematic settings);
# `certgrasp reach --robot yumi --recompute` rebuilds them.
reach: {x: [-0.28, 0.34], y: [-0.50, 0.50], step: 0.02, validation_samples: 200,
        cache: reach_yumi.json}

ik:
  damping: 1.0e-6               # plus |error|^2 (Levenberg-style)
  max_iterations: 200
  tol_position: 1.0e-5          # m
  tol_rotation: 1.0e-4          # rad
  posture_gain: 0.05            # null-space pull towards `preferred`
  joint_margin: 0.02            # rad kept from every joint limit
  max_step: 0.3                 # rad per iteration

trajectory:
  cartesian_step: 0.002         # m: finger travel between consecutive joint points
  accel_time: 0.2               # s: trapezoid ramp per segment (robot stops at waypoints)
  position_tolerance: 0.001     # m: FK vs planned finger positions
  vertical_tolerance_deg: 2.0   # finger axis vs grasp-plane normal
  interpolation_tolerance: 0.001  # m: joint-space midpoints vs straight finger segments

# Collision model for the trajectory check: convex hulls of the real links' collision meshes
# (yumi_collision.yaml, shapes in the URDF link frames), the URDF's own geometry for the
# fingers and the body, and the table plane. Each arm's links 3-7, gripper and fingers are
# checked against the other arm's, against the body and against the table.
collision:
  hulls: yumi_collision.yaml
  links:
    right: {link_3: yumi_link_3_r, link_4: yumi_link_4_r, link_5: yumi_link_5_r,
            link_6: yumi_link_6_r, link_7: yumi_link_7_r, gripper_base: gripper_r_base}
    left:  {link_3: yumi_link_3_l, link_4: yumi_link_4_l, link_5: yumi_link_5_l,
            link_6: yumi_link_6_l, link_7: yumi_link_7_l, gripper_base: gripper_l_base}
  urdf_links:                   # the thin cylindrical fingers, as in urdf/yumi.urdf
    right: [gripper_r_finger_r, gripper_r_finger_l]
    left: [gripper_l_finger_r, gripper_l_finger_l]
  static: [yumi_body, yumi_base_link]
  clearance: 0.0
