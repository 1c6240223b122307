# Point Grey Bumblebee stereo camera (640x480, ~12 cm baseline) on a Directed Perception
# PTU-D46-17.5, as in Forssen (CRV 2007), sec. 3.1. Uncalibrated look: barrel distortion,
# off-centre principal points, and a right camera slightly rotated against the left.
#
# Frames (REP 103, metres): base = on the pan axis at the mounting plate, x forward, y left, z up.
# tilt_axis_m is the tilt axis origin in the pan frame; camera positions are optical centres in
# the tilt frame. Angles in degrees; positive pan turns left, positive tilt turns up.
name: bumblebee_ptu_d46
image_size: [640, 480]            # width, height (pixels), both cameras

ptu:
  pan_limits_deg: [-90.0, 90.0]
  tilt_limits_deg: [-47.0, 31.0]
  resolution_deg: 0.0129          # degrees per position step (eighth-step mode)
  max_speed_deg_s: 60.0
  acceleration_deg_s2: 300.0
  settle_time_s: 0.05             # mechanical ringing after a move
  base_speed_deg_s: 0.0           # start/stop speed reached at once (0: pure trapezoid)

tilt_axis_m: [0.0, 0.0, 0.052]    # tilt axis 5.2 cm above the base plate, on the pan axis

cameras:
  left:
    position_m: [0.034, 0.060, 0.061]   # 3.4 cm in front of, 6.1 cm above the tilt axis
    rotation_deg: {roll: 0.0, pitch: 0.0, yaw: 0.0}
    focal_px: [461.8, 460.9]
    principal_point_px: [322.7, 236.1]
    distortion: [-0.2810, 0.0820, 0.00060, -0.00040, 0.0]   # k1 k2 p1 p2 k3 (OpenCV)
  right:
    position_m: [0.035, -0.060, 0.060]
    rotation_deg: {roll: 0.75, pitch: -0.6, yaw: 0.35}   # vertical axes not aligned
    focal_px: [458.9, 459.6]
    principal_point_px: [317.9, 243.2]
    distortion: [-0.2690, 0.0760, -0.00030, 0.00050, 0.0]

imaging:
  blur_sigma_px: 0.6              # optics point-spread function (Gaussian sigma, pixels)
  read_noise_dn: 1.5              # additive sensor noise, 8-bit grey levels (std)
  shot_noise_gain: 0.015          # signal-dependent noise variance per grey level
  frame_rate_hz: 30.0
  background_dn: 40.0             # grey level where no surface is hit
