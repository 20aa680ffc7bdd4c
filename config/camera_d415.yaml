# Intel RealSense D415 colour camera, 1280x720: standard ROS camera-info YAML
# (the layout camera_calibration writes and camera drivers load).
# Intrinsics are typical of a D415 colour sensor (70 deg x 43 deg field of view).
# The distortion is a mild plumb_bob (k1, k2, p1, p2, k3) used by the synthetic camera;
# replace this file with your own calibration (or rely on the driver's camera_info topic).
image_width: 1280
image_height: 720
camera_name: d415_color
camera_matrix:
  rows: 3
  cols: 3
  data: [915.2, 0.0, 641.3, 0.0, 914.6, 362.7, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.085, -0.21, 0.0006, -0.0004, 0.11]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [915.2, 0.0, 641.3, 0.0, 0.0, 914.6, 362.7, 0.0, 0.0, 0.0, 1.0, 0.0]
