# Rethink Baxter from example-robot-data, through the same code path as the YuMi: the robot is
# configuration. SI units. Baxter's electric grippers differ from YuMi's: one prismatic jaw
# per hand (l_gripper_l_finger_joint) with the other mimicking it (multiplier -1), jaws moving
# along the gripper's y axis, paddle tips; we use the tip links' origins as point fingers.
robot: baxter
urdf: example-robot-data://baxter_description/urdf/baxter.urdf
base_frame: base                # x forward, y left, z up; the torso frame

# A table 0.2 m below Baxter's base frame (typical for a Baxter on its pedestal).
table_z: -0.20
grasp_frame: {xyz: [0.65, 0.0, -0.197], rpy: [0.0, 0.0, 0.0]}

finger_radius: 0.005            # treating the paddle tips as thin fingers
finger_length: 0.1127           # jaw origin to tip link (from the URDF)
opening_margin: 0.001           # opening 0.0315 .. 0.0732 m between the tip origins
approach_height: 0.08
velocity_scale: 0.25
stream_rate_hz: 100
# Gripper footprint [along the closing axis, across] (m) and the clearance between the two
# hands' footprints. Not measured from Baxter's meshes: the square around the disc of radius
# 67.5 mm that the former 0.14 m distance between centres stood for, so no less safe.
gripper_footprint: [0.135, 0.135]
hand_clearance: 0.005
yaw_candidates: [1.5707963267948966, -1.5707963267948966]
locked_joints: {head_pan: 0.0}

arms:
  right:
    joints: [right_s0, right_s1, right_e0, right_e1, right_w0, right_w1, right_w2]
    gripper_joint: r_gripper_l_finger_joint   # r_gripper_r_finger_joint mimics it
    gripper_frame: right_gripper_base_link
    jaw_tips: [r_gripper_r_finger_tip, r_gripper_l_finger_tip]
    planner_fingers: [0, 1]
    finger_direction: [0.0, 0.0, 1.0]
    # fingers down at grasp-frame (0, -0.15), yaw 90 deg, far from the joint limits
    seed: [0.57, -0.2, 0.69, 1.11, -0.88, 0.94, 0.57]
    preferred: [0.57, -0.2, 0.69, 1.11, -0.88, 0.94, 0.57]
    reach_y: [-0.45, 0.05]
  left:
    joints: [left_s0, left_s1, left_e0, left_e1, left_w0, left_w1, left_w2]
    gripper_joint: l_gripper_l_finger_joint
    gripper_frame: left_gripper_base_link
    jaw_tips: [l_gripper_r_finger_tip, l_gripper_l_finger_tip]
    planner_fingers: [2, 3]
    finger_direction: [0.0, 0.0, 1.0]
    seed: [-0.59, -0.22, -0.65, 1.11, 0.83, 0.92, -0.55]
    preferred: [-0.59, -0.22, -0.65, 1.11, 0.83, 0.92, -0.55]
    reach_y: [-0.05, 0.45]

reach: {x: [-0.25, 0.20], y: [-0.45, 0.45], step: 0.05, validation_samples: 30,
        cache: reach_baxter.json}
