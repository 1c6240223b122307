# The left camera of config/rigs/bumblebee_ptu_d46.yaml in camera_calibration's format (what the sim node
# publishes on stereo/left/camera_info): no rectification; the right camera's P holds Tx = -fx * baseline.
image_width: 640
image_height: 480
camera_name: bumblebee_ptu_d46_left
camera_matrix:
  rows: 3
  cols: 3
  data: [461.8, 0.0, 322.7, 0.0, 460.9, 236.1, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.281, 0.082, 0.0006, -0.0004, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [461.8, 0.0, 322.7, 0.0, 0.0, 460.9, 236.1, 0.0, 0.0, 0.0, 1.0, 0.0]
