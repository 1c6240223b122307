# The messy world: what ordinary cameras and an ordinary lab add to the clean simulation, every
# phenomenon on, with the defaults of saccade_sim.world_specs (a test holds the two together).
# A phenomenon's name as a world ("compression", "movers", ...) takes its settings from here.
# Your own world: a file with `base: messy` (or a combination such as `base: photometric,movers`)
# and the keys you change; `<phenomenon>: null` switches one off. Units in the key names. See docs/world.md.
name: messy
seed: 0                        # the world's own properties: generated movers and parts, each camera's fixed patterns
exposure_s: 0.010              # exposure time without auto-exposure, and the nominal exposure of the scene's grey levels

auto_exposure:                 # each camera's own loop: exposure time first, then analog gain
  target_dn: 110.0             # mean grey level aimed at
  time_constant_s: 0.4         # the loop's lag
  time_constant_spread: 0.3    # log-normal spread of the lag between the two cameras
  drift: 0.08                  # std of each camera's slow metering drift (log): left/right gains differ by up to ~25 %
  drift_period_s: [4.0, 40.0]
  min_exposure_s: 0.0002
  max_exposure_s: 0.020
  max_gain: 8.0

illumination:                  # the room's light wandering slowly (clouds, a lamp dimming)
  drift: 0.10                  # std of the log light level
  drift_period_s: [15.0, 120.0]

flicker:                       # mains lamps, integrated over each row's exposure window
  frequency_hz: 100.0          # twice the mains frequency (50 Hz mains; 120 for 60 Hz)
  depth: 0.10                  # modulation amplitude relative to the mean light

vignetting:                    # cos(theta)^(4 strength), per camera
  strength: 0.35
  spread: 0.15                 # relative difference between the cameras
  centre_offset_px: 8.0        # std of the falloff centre's offset from the principal point

motion_blur:                   # rows integrate over their exposure window while something moves
  max_step_px: 1.5             # image motion between two sub-exposures at most
  max_samples: 8

rolling_shutter:
  readout_s: 0.025             # first row to last row

frame_drops:
  probability: 0.03            # per camera and frame

stamp_jitter:
  std_s: 0.002
  offset_s: 0.004              # stamp minus the true exposure start

compression:                   # MJPEG
  quality: 80
  quality_spread: 5            # each camera's quality within +-5

movers:                        # the scene's own `movers:`, else generated from its geometry
  people: 1
  doors: 1
  objects: 1                   # carried across at chest height
  walking_speed_m_s: [1.0, 1.5]
  carrying_speed_m_s: [0.7, 1.2]
  distance_m: [1.5, 4.0]

head_fixed:                    # the rig's own `head_fixed:`, else a cable and a bracket generated from its cameras
  aperture_mm: 2.0             # lens aperture diameter: how blurred the near parts are
  focus_m: 2.5

scene_change:                  # on request between exploration and centring (head.change_scene(), sim/change_scene)
  fraction: 0.3                # share of the movable boxes moved (at least one)
  shift_m: [0.1, 0.4]
  yaw_deg: 20.0
  max_size_m: 1.0              # boxes up to this size count as movable
  light_factor: 0.7            # light level after the switch

sensor_defects:
  hot_fraction: 0.0002
  hot_dn: 60.0                 # at the nominal exposure; grows with exposure and gain
  dead_fraction: 0.00005
  prnu: 0.01                   # pixel gain non-uniformity (std)
  dsnu_dn: 0.5                 # dark offset non-uniformity (std, grey levels)

stereo_desync:                 # two free-running cameras
  offset_s: 0.004              # the right exposure starts this long after the left
  jitter_s: 0.0005
