# Test rig (not a product): a wide baseline (30 cm), cameras 12 cm in front of and 10 cm above the tilt axis,
# 752x480 images, strong barrel distortion with k3, a tilt axis off the pan axis. The tests fit the head
# geometry and centre on it to show nothing is tuned to the Bumblebee.
name: wide_baseline_752
image_size: [752, 480]
ptu:
  pan_limits_deg: [-120.0, 120.0]
  tilt_limits_deg: [-40.0, 35.0]
  resolution_deg: 0.0257
  max_speed_deg_s: 80.0
  acceleration_deg_s2: 400.0
  settle_time_s: 0.05
  base_speed_deg_s: 0.0
tilt_axis_m: [0.03, 0.0, 0.09]
cameras:
  left:
    position_m: [0.12, 0.15, 0.10]
    rotation_deg: {roll: -0.4, pitch: 1.0, yaw: -1.5}
    focal_px: [520.0, 518.5]
    principal_point_px: [380.2, 236.0]
    distortion: [-0.33, 0.13, 0.0008, -0.0005, -0.02]
  right:
    position_m: [0.125, -0.15, 0.095]
    rotation_deg: {roll: 0.9, pitch: -0.8, yaw: 1.8}
    focal_px: [523.0, 522.0]
    principal_point_px: [371.5, 244.8]
    distortion: [-0.31, 0.11, -0.0004, 0.0006, -0.015]
imaging:
  blur_sigma_px: 0.7
  read_noise_dn: 2.0
  shot_noise_gain: 0.02
  frame_rate_hz: 25.0
  background_dn: 35.0
