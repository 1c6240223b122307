# Defaults of the ptu_driver node (saccade_ptu_driver), ROS 2 parameter-file format:
#   ros2 run saccade_ptu_driver ptu_driver --ros-args --params-file config/ptu_driver.yaml
# Angles on the ROS side are radians (joint_states, ptu/cmd); the values here say their units.
/**:  # the node this file is given to, in any namespace (a bare `ptu_driver:` key would match only /ptu_driver)
  ros__parameters:
    port: auto                      # device, pty or pyserial URL (/dev/ttyUSB0, socket://host:4000); auto: the sim's pty link in this namespace
    baud: 9600
    timeout_s: 1.0                  # longest wait for one reply
    reset_timeout_s: 30.0
    joint_names: [ptu_pan, ptu_tilt]
    publish_rate_hz: 10.0           # joint_states; each sample is one position query (PP TP)
    rest_rate_hz: 2.0               # joint_states once the unit has rested 1 s (a command wakes it at once); 0: publish_rate_hz always
    default_speed_deg_s: 30.0       # set at every (re)connection; 0 keeps the unit's speed
    limits_mode: clamp              # clamp | reject out-of-limit targets and speeds
    invert_pan: false
    invert_tilt: false
    settle_s: 0.1
    reconnect_interval_s: 1.0
    diagnostics_period_s: 1.0
    error_warn_s: 10.0              # /diagnostics reads WARN this long after a link error, then OK again (with the count)
