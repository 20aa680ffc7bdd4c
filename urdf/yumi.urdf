<?xml version="1.0"?>
<!--
  ABB YuMi (IRB 14000) for certgrasp_ros, written from the published kinematic facts of the
  community ROS description (joint names, origins, axes, limits; kinematic order of each arm
  1, 2, 7, 3, 4, 5, 6). No meshes: cylinders and boxes stand in for the links.

  Grippers: the smart gripper base is mounted on yumi_link_7_X by the fixed joint
  yumi_link_7_X_joint (xyz 0 0 0.007, rpy 0 0 pi). Its jaws gripper_X_finger_r (prismatic
  gripper_X_joint, 0..25 mm) and gripper_X_finger_l (gripper_X_joint_m, mimicking
  gripper_X_joint) move apart along the gripper base x axis. The stock pads are replaced by thin
  vertical cylinders (the paper's point fingers): radius 0.004 m, length 0.05 m from the jaw
  origin towards +z of the gripper base (down when the fingers stand vertical). Each cylinder
  axis sits 0.004 m outside its jaw origin along the opening direction, so the two cylinders
  touch when the gripper is closed and the distance between the finger axes is
  2 * (q + 0.004) m for gripper joint value q.
  The fixed link gripper_X_finger_Y_tip marks the point finger: the cylinder axis at its free
  end. It must agree with config/yumi.yaml (finger_radius, finger_length); a test checks it.
-->
<robot name="yumi">
  <material name="grey"><color rgba="0.7 0.7 0.7 1"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.2 1"/></material>
  <link name="yumi_base_link">
    <visual>
      <origin xyz="-0.05 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.4 0.5 0.04"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="-0.05 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.4 0.5 0.04"/></geometry>
    </collision>
  </link>
  <link name="yumi_body">
    <visual>
      <origin xyz="-0.04 0 0.23" rpy="0 0 0"/>
      <geometry><box size="0.22 0.22 0.38"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="-0.04 0 0.23" rpy="0 0 0"/>
      <geometry><box size="0.22 0.22 0.38"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="15.0"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
  </link>
  <joint name="yumi_base_link_to_body" type="fixed">
    <parent link="yumi_base_link"/>
    <child link="yumi_body"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="yumi_link_1_r">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.12"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.12"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_1_r" type="revolute">
    <parent link="yumi_body"/>
    <child link="yumi_link_1_r"/>
    <origin xyz="0.05355 -0.0725 0.41492" rpy="-0.9795 -0.5682 -2.3155"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.94087978961" upper="2.94087978961" effort="300" velocity="3.14159265359"/>
  </joint>
  <link name="yumi_link_2_r">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_2_r" type="revolute">
    <parent link="yumi_link_1_r"/>
    <child link="yumi_link_2_r"/>
    <origin xyz="0.03 0.0 0.1" rpy="1.57079632679 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.50454747661" upper="0.759218224618" effort="300" velocity="3.14159265359"/>
  </joint>
  <link name="yumi_link_3_r">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_7_r" type="revolute">
    <parent link="yumi_link_2_r"/>
    <child link="yumi_link_3_r"/>
    <origin xyz="-0.03 0.17283 0.0" rpy="-1.57079632679 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.94087978961" upper="2.94087978961" effort="300" velocity="3.14159265359"/>
  </joint>
  <link name="yumi_link_4_r">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_3_r" type="revolute">
    <parent link="yumi_link_3_r"/>
    <child link="yumi_link_4_r"/>
    <origin xyz="-0.04188 0.0 0.07873" rpy="1.57079632679 -1.57079632679 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.15548162621" upper="1.3962634016" effort="300" velocity="3.14159265359"/>
  </joint>
  <link name="yumi_link_5_r">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.09"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.09"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_4_r" type="revolute">
    <parent link="yumi_link_4_r"/>
    <child link="yumi_link_5_r"/>
    <origin xyz="0.0405 0.16461 0.0" rpy="-1.57079632679 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-5.06145483078" upper="5.06145483078" effort="300" velocity="6.98131700798"/>
  </joint>
  <link name="yumi_link_6_r">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.07"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.07"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_5_r" type="revolute">
    <parent link="yumi_link_5_r"/>
    <child link="yumi_link_6_r"/>
    <origin xyz="-0.027 0.0 0.10039" rpy="1.57079632679 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.53588974176" upper="2.40855436775" effort="300" velocity="6.98131700798"/>
  </joint>
  <link name="yumi_link_7_r">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_6_r" type="revolute">
    <parent link="yumi_link_6_r"/>
    <child link="yumi_link_7_r"/>
    <origin xyz="0.027 0.029 0.0" rpy="-1.57079632679 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.99680398707" upper="3.99680398707" effort="300" velocity="6.98131700798"/>
  </joint>
  <link name="gripper_r_base">
    <visual>
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><box size="0.05 0.035 0.075"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><box size="0.05 0.035 0.075"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="yumi_link_7_r_joint" type="fixed">
    <parent link="yumi_link_7_r"/>
    <child link="gripper_r_base"/>
    <origin xyz="0.0 0.0 0.007" rpy="0.0 0.0 3.14159265359"/>
  </joint>
  <link name="gripper_r_finger_r">
    <visual>
      <origin xyz="0.004 0.0065 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.008 0.016 0.02"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.004 0.0065 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.008 0.016 0.02"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.004 0.0065 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.05"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="-0.004 0.0065 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.05"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05"/>
    </inertial>
  </link>
  <joint name="gripper_r_joint" type="prismatic">
    <parent link="gripper_r_base"/>
    <child link="gripper_r_finger_r"/>
    <origin xyz="0.0 -0.0065 0.0837" rpy="0.0 0.0 0.0"/>
    <axis xyz="-1.0 0.0 0.0"/>
    <limit lower="0.0" upper="0.025" effort="300" velocity="2.0"/>
  </joint>
  <link name="gripper_r_finger_r_tip">
  </link>
  <joint name="gripper_r_finger_r_tip_joint" type="fixed">
    <parent link="gripper_r_finger_r"/>
    <child link="gripper_r_finger_r_tip"/>
    <origin xyz="-0.004 0.0065 0.05" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="gripper_r_finger_l">
    <visual>
      <origin xyz="0.004 0.0065 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.008 0.016 0.02"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.004 0.0065 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.008 0.016 0.02"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.004 0.0065 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.05"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="-0.004 0.0065 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.05"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05"/>
    </inertial>
  </link>
  <joint name="gripper_r_joint_m" type="prismatic">
    <parent link="gripper_r_base"/>
    <child link="gripper_r_finger_l"/>
    <origin xyz="0.0 0.0065 0.0837" rpy="0.0 0.0 3.14159265359"/>
    <axis xyz="-1.0 0.0 0.0"/>
    <limit lower="0.0" upper="0.025" effort="300" velocity="2.0"/>
    <mimic joint="gripper_r_joint" multiplier="1" offset="0"/>
  </joint>
  <link name="gripper_r_finger_l_tip">
  </link>
  <joint name="gripper_r_finger_l_tip_joint" type="fixed">
    <parent link="gripper_r_finger_l"/>
    <child link="gripper_r_finger_l_tip"/>
    <origin xyz="-0.004 0.0065 0.05" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="yumi_link_1_l">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.12"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.12"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_1_l" type="revolute">
    <parent link="yumi_body"/>
    <child link="yumi_link_1_l"/>
    <origin xyz="0.05355 0.0725 0.41492" rpy="0.9781 -0.5716 2.318"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.94087978961" upper="2.94087978961" effort="300" velocity="3.14159265359"/>
  </joint>
  <link name="yumi_link_2_l">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_2_l" type="revolute">
    <parent link="yumi_link_1_l"/>
    <child link="yumi_link_2_l"/>
    <origin xyz="0.03 0.0 0.1" rpy="1.57079632679 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.50454747661" upper="0.759218224618" effort="300" velocity="3.14159265359"/>
  </joint>
  <link name="yumi_link_3_l">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_7_l" type="revolute">
    <parent link="yumi_link_2_l"/>
    <child link="yumi_link_3_l"/>
    <origin xyz="-0.03 0.17283 0.0" rpy="-1.57079632679 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.94087978961" upper="2.94087978961" effort="300" velocity="3.14159265359"/>
  </joint>
  <link name="yumi_link_4_l">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_3_l" type="revolute">
    <parent link="yumi_link_3_l"/>
    <child link="yumi_link_4_l"/>
    <origin xyz="-0.04188 0.0 0.07873" rpy="1.57079632679 -1.57079632679 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.15548162621" upper="1.3962634016" effort="300" velocity="3.14159265359"/>
  </joint>
  <link name="yumi_link_5_l">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.09"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.09"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_4_l" type="revolute">
    <parent link="yumi_link_4_l"/>
    <child link="yumi_link_5_l"/>
    <origin xyz="0.0405 0.16461 0.0" rpy="-1.57079632679 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-5.06145483078" upper="5.06145483078" effort="300" velocity="6.98131700798"/>
  </joint>
  <link name="yumi_link_6_l">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.07"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.07"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_5_l" type="revolute">
    <parent link="yumi_link_5_l"/>
    <child link="yumi_link_6_l"/>
    <origin xyz="-0.027 0.0 0.10039" rpy="1.57079632679 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.53588974176" upper="2.40855436775" effort="300" velocity="6.98131700798"/>
  </joint>
  <link name="yumi_link_7_l">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="yumi_joint_6_l" type="revolute">
    <parent link="yumi_link_6_l"/>
    <child link="yumi_link_7_l"/>
    <origin xyz="0.027 0.029 0.0" rpy="-1.57079632679 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.99680398707" upper="3.99680398707" effort="300" velocity="6.98131700798"/>
  </joint>
  <link name="gripper_l_base">
    <visual>
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><box size="0.05 0.035 0.075"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><box size="0.05 0.035 0.075"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="yumi_link_7_l_joint" type="fixed">
    <parent link="yumi_link_7_l"/>
    <child link="gripper_l_base"/>
    <origin xyz="0.0 0.0 0.007" rpy="0.0 0.0 3.14159265359"/>
  </joint>
  <link name="gripper_l_finger_r">
    <visual>
      <origin xyz="0.004 0.0065 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.008 0.016 0.02"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.004 0.0065 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.008 0.016 0.02"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.004 0.0065 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.05"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="-0.004 0.0065 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.05"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05"/>
    </inertial>
  </link>
  <joint name="gripper_l_joint" type="prismatic">
    <parent link="gripper_l_base"/>
    <child link="gripper_l_finger_r"/>
    <origin xyz="0.0 -0.0065 0.0837" rpy="0.0 0.0 0.0"/>
    <axis xyz="-1.0 0.0 0.0"/>
    <limit lower="0.0" upper="0.025" effort="300" velocity="2.0"/>
  </joint>
  <link name="gripper_l_finger_r_tip">
  </link>
  <joint name="gripper_l_finger_r_tip_joint" type="fixed">
    <parent link="gripper_l_finger_r"/>
    <child link="gripper_l_finger_r_tip"/>
    <origin xyz="-0.004 0.0065 0.05" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="gripper_l_finger_l">
    <visual>
      <origin xyz="0.004 0.0065 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.008 0.016 0.02"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.004 0.0065 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.008 0.016 0.02"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.004 0.0065 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.05"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="-0.004 0.0065 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.05"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05"/>
    </inertial>
  </link>
  <joint name="gripper_l_joint_m" type="prismatic">
    <parent link="gripper_l_base"/>
    <child link="gripper_l_finger_l"/>
    <origin xyz="0.0 0.0065 0.0837" rpy="0.0 0.0 3.14159265359"/>
    <axis xyz="-1.0 0.0 0.0"/>
    <limit lower="0.0" upper="0.025" effort="300" velocity="2.0"/>
    <mimic joint="gripper_l_joint" multiplier="1" offset="0"/>
  </joint>
  <link name="gripper_l_finger_l_tip">
  </link>
  <joint name="gripper_l_finger_l_tip_joint" type="fixed">
    <parent link="gripper_l_finger_l"/>
    <child link="gripper_l_finger_l_tip"/>
    <origin xyz="-0.004 0.0065 0.05" rpy="0.0 0.0 0.0"/>
  </joint>
</robot>
