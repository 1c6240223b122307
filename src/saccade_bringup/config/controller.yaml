# Defaults of the controller node (saccade_controller), ROS 2 parameter-file format:
#   ros2 run saccade_controller controller --ros-args --params-file config/controller.yaml
/**:  # the node this file is given to, in any namespace (a bare `controller:` key would match only /controller)
  ros__parameters:
    model_path: data/forward.model    # reloaded when learner/train rewrites it
    lifelong_mode: "off"              # off | append | replace (paper sec. 7)
    lifelong_all_vectors: false       # learn from every vector of a centring saccade, not only the target's
    save_every: 10                    # save the model after this many learned saccades (0: never)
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
    ratio: 0.6
    pick_radius_px: 10.0              # a requested pixel must be this close to a stereo correspondence
    random_still_check: true          # random_feature: look twice, pick only a correspondence that kept still
    redetect_radius_px: 30.0
    redetect_scope: window            # window (SIFT around the expected position) | image (the whole pair) | radius
    max_error_px: 5.0                 # a search predicting more than this has diverged
    random_seed: 0
    planner: learned                  # learned (the forward model) | geometric (no-learning pinhole baseline)
    nominal_focal_length_px: 460.0    # the geometric baseline's assumed focal length
