# Defaults of the sim node (saccade_sim), ROS 2 parameter-file format:
#   ros2 run saccade_sim sim --ros-args --params-file config/sim.yaml
/**:  # the node this file is given to, in any namespace (a bare `sim:` key would match only /sim)
  ros__parameters:
    rig: bumblebee_ptu_d46          # config/rigs/<name>.yaml or a path
    scene: lab                      # config/scenes/<name>.yaml or a path
    rate_hz: 15.0
    seed: 0                         # sensor noise of frame f from (seed, f)
    noise: true
    pty_link: auto                  # the ptu_driver's port; auto: one per namespace (/tmp/saccade_ptu, /tmp/saccade_ptu-head1 in /head1); '': none, the pty's path on sim/ptu_port
    emulator_baud: 9600             # pace the line both ways like the unit's 9600-baud line (0: unpaced)
    reset_duration_s: 3.0
    left_frame_id: left_camera_optical_frame    # the robot model's optical frames (saccade_description)
    right_frame_id: right_camera_optical_frame
    publish_ground_truth: false
    joint_names: [ptu_pan, ptu_tilt]
    image_reliability: reliable     # reliable | best_effort (a reliable writer also serves sensor-data subscribers)
    render_unsubscribed: false      # render only while someone subscribes to an image topic
    capture_mode: on_request        # a pair only when asked on stereo/trigger (the graph's nodes ask) | stream_and_request (also the 15 Hz stream, for a viewer) | stream
    compressed_format: png          # .../image_raw/compressed: png (lossless) | jpeg (about 4x smaller)
    jpeg_quality: 90
    world: clean                    # what real cameras and rooms add: clean | messy | a phenomenon | a,b | config/worlds/<name> | a path (docs/world.md)
    world_overrides: ""             # settings over the world, e.g. "{compression: {quality: 60}, frame_drops: null}"
