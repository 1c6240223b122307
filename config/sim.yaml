# Defaults of the sim node (saccade_sim), ROS 2 parameter-file format:
#   ros2 run saccade_sim sim --ros-args --params-file config/sim.yaml
sim:
  ros__parameters:
    rig: bumblebee_ptu_d46          # config/rigs/<name>.yaml or a path
    scene: lab                      # config/scenes/<name>.yaml or a path
    rate_hz: 15.0
    seed: 0                         # sensor noise of frame f from (seed, f)
    noise: true
    pty_link: /tmp/saccade_ptu      # the ptu_driver's port; '' publishes the bare pty path on sim/ptu_port only
    emulator_baud: 9600             # pace the line both ways like the unit's 9600-baud line (0: unpaced)
    reset_duration_s: 3.0
    left_frame_id: stereo_left_optical
    right_frame_id: stereo_right_optical
    publish_ground_truth: false
    joint_names: [ptu_pan, ptu_tilt]
    image_reliability: reliable     # reliable | best_effort (a reliable writer also serves sensor-data subscribers)
    render_unsubscribed: false      # render only while someone subscribes to an image topic
    capture_mode: on_request        # a pair only when asked on stereo/trigger (the graph's nodes ask) | stream_and_request (also the 15 Hz stream, for a viewer) | stream
    compressed_format: png          # .../image_raw/compressed: png (lossless) | jpeg (about 4x smaller)
    jpeg_quality: 90
