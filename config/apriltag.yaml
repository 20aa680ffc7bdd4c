# AprilTag perception: which tags mark which object, and where the camera is.
# Names follow apriltag_ros (family, size, tag.ids / tag.frames / tag.sizes, max_hamming).
# Units: metres, radians (URDF roll-pitch-yaw). See docs/perception.md.
family: 36h11           # tag36h11
size: 0.04              # default tag edge = OUTER BLACK SQUARE (not the white border), m
max_hamming: 0          # bit errors accepted when decoding (0 = exact codes only)
refine: edge            # corner refinement: edge (default) | apriltag | subpix | contour | none
decimate: 1.0           # quad detection on an image decimated by this factor
blur: 0.0               # Gaussian sigma (px) before quad detection
gamma: auto             # image intensity encoding; edges are located in linear light.
                        # auto: estimated per tag from its black border's width; a number
                        # overrides it (2.2 sRGB-like colour cameras, 1.0 linear data)
tag:                    # parallel lists; a length mismatch is a startup error
  ids:    [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]
  frames: [T_tag, rpg01_tag, rpg02_tag, rpg03_tag, rpg04_tag, rpg05_tag, rpg06_tag,
           rpg07_tag, rpg08_tag, rpg09_tag, rpg10_tag, rpg11_tag, rpg12_tag, square_tag]
  sizes:  [0.04, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04,
           0.04]
camera:
  info: camera_d415.yaml            # intrinsics (camera-info YAML) for offline use
  frame: camera_color_optical_frame # optical frame: z forward, x right, y down
  base_frame: yumi_base_link
  rectified: false                  # true: images are rectified, use the projection matrix P
  # Extrinsics: pose of the camera OPTICAL frame in the base frame. Here: 0.58 m above the
  # table, 0.22 m beyond the grasp frame origin, looking down at it (about 21 deg from
  # vertical), image top pointing away from the robot (+x).
  pose_in_base: {xyz: [0.62, 0.0, 0.58], rpy: [2.779048416325286, 0.0, -1.5707963267948966]}
# Grasp plane (table surface) in the base frame. Used only when config/yumi.yaml has no
# grasp_frame (the robot config is the authority).
grasp_frame: {xyz: [0.40, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
# Per object: its tag and where the tag is printed on it (tag frame in the object frame).
# The tag lies flat on the object's top face (15 mm above the table), centred on the
# object's reference point, tag x along object x.
objects:
  T:     {tag_id: 0,  tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  rpg01: {tag_id: 1,  tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  rpg02: {tag_id: 2,  tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  rpg03: {tag_id: 3,  tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  rpg04: {tag_id: 4,  tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  rpg05: {tag_id: 5,  tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  rpg06: {tag_id: 6,  tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  rpg07: {tag_id: 7,  tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  rpg08: {tag_id: 8,  tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  rpg09: {tag_id: 9,  tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  rpg10: {tag_id: 10, tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  rpg11: {tag_id: 11, tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  rpg12: {tag_id: 12, tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}
  square: {tag_id: 13, tag_pose_in_object: {xyz: [0.0, 0.0, 0.015], rpy: [0.0, 0.0, 0.0]}}  # the demo's object
