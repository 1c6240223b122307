# The right camera of config/rigs/bumblebee_ptu_d46.yaml in camera_calibration's format (what the sim node
# publishes on stereo/right/camera_info): no rectification; the right camera's P holds Tx = -fx * baseline.
image_width: 640
image_height: 480
camera_name: bumblebee_ptu_d46_right
camera_matrix:
  rows: 3
  cols: 3
  data: [458.9, 0.0, 317.9, 0.0, 459.6, 243.2, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.269, 0.076, -0.0003, 0.0005, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [458.9, 0.0, 317.9, -55.07182403389231, 0.0, 459.6, 243.2, 0.0, 0.0, 0.0,
    1.0, 0.0]
