# Defaults of the learner node (saccade_learner), ROS 2 parameter-file format:
#   ros2 run saccade_learner learner --ros-args --params-file config/learner.yaml
# Angles here are degrees (the core's unit); on the wire (joint_states, ptu/cmd) they are radians.
/**:  # the node this file is given to, in any namespace (a bare `learner:` key would match only /learner)
  ros__parameters:
    dataset: data/explore.samples     # learner/explore appends here (resumed if it exists)
    model_path: data/forward.model    # learner/train writes here
    rig: bumblebee_ptu_d46            # recorded in the sample set's metadata
    scene: lab
    joint_names: [ptu_pan, ptu_tilt]
    pan_limits_deg: [-360.0, 360.0]   # narrow the unit's limits (the driver's ptu/limits); [-360, 360]: all of them
    tilt_limits_deg: [-360.0, 360.0]
    resolution_deg: 0.0               # 0: the unit's step (ptu/limits), else learned from the joint_states positions
    urdf_path: ""                     # a URDF whose joint limits are the range if the driver publishes no ptu/limits
    limits_timeout_s: 5.0             # wait this long after the driver's first joint_states for its ptu/limits
    stereo_tolerance_s: 0.0           # left/right stamps this close make a pair; 0: half the frame interval
    settle_time_s: 0.1
    move_timeout_s: 15.0
    frame_timeout_s: 5.0
    image_reliability: reliable
    image_transport: raw              # raw | compressed (stereo/*/image_raw/compressed: PNG/JPEG for slow links)
    capture_trigger: true             # ask for each captured pair on stereo/trigger (camera capture_mode *request)
    n_candidates: 50                  # eq. 5: candidate states per saccade
    box_side_deg: 0.0                 # candidate box side around the current state; 0: the field of view, learned (paper: 50)
    bandwidth_deg: 1.0                # eq. 4 kernel width
    ratio: 0.6                        # Lowe's ratio test on top of the paper's mutual checks (0: off)
    random_seed: 0
    heldout_fraction: 0.1             # learner/train: last saccades held out for the RMS check
    max_heldout_median_deg: 0.2       # learner/train: refuse a model whose median held-out error is above this (previous kept)
    max_heldout_p90_deg: 1.8          # learner/train: ... or whose 90th-percentile held-out error is above this
