# Defaults of the state_publisher node (saccade_description), ROS 2 parameter-file format:
#   ros2 run saccade_description state_publisher --ros-args --params-file config/state_publisher.yaml
# robot_description, /tf_static and /tf from joint_states (the same tree as robot_state_publisher makes from the same
# URDF), and the learned camera frames from the controller's model file (docs/robot.md).
/**:
  ros__parameters:
    rig: bumblebee_ptu_d46          # config/rigs/<name>.yaml or a path: the robot model is generated from it
    urdf_file: ""                   # a URDF file instead (e.g. xacro's output of a whole robot)
    frame_prefix: ""                # e.g. left_head/ (two heads in one graph)
    joint_names: [ptu_pan, ptu_tilt]
    publish_robot: true             # false: only the learned frames, beside robot_state_publisher
    model_path: data/forward.model  # the controller's model file; '' for no learned frames
    baseline_m: 0.0                 # 0: the robot model's baseline (or -P[3]/P[0] of the right camera_info)
