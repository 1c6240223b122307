# The Bumblebee rig of bumblebee_ptu_d46.yaml on the faster PTU-D46-17 instead of the -17.5:
# 4x coarser steps (0.0514 deg, 185.14 arc-seconds) and up to 300 deg/s (the two models' catalogue
# figures). The acceleration is an assumption (the catalogue gives none). Used by
# `bench/bench_graph.py --rig bumblebee_ptu_d46_17` to show how fast exploration gets when the unit
# is not the limit; the paper's unit is the -17.5.
name: bumblebee_ptu_d46_17
image_size: [640, 480]            # width, height (pixels), both cameras

ptu:
  pan_limits_deg: [-90.0, 90.0]
  tilt_limits_deg: [-47.0, 31.0]
  resolution_deg: 0.0514          # degrees per position step (185.14 arc-seconds)
  max_speed_deg_s: 300.0
  acceleration_deg_s2: 1200.0      # assumed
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
