# What the pan-tilt unit can do, as the driver read it from the unit (latched on ptu/limits, sent
# again after every reconnection). The learner and the controller take the head's limits from here;
# their own limit parameters only narrow them. Angles in radians (REP 103: positive pan turns left,
# positive tilt turns up), speeds in rad/s.
std_msgs/Header header
float64 pan_min                    # reachable pan range (rad)
float64 pan_max
float64 tilt_min                   # reachable tilt range (rad)
float64 tilt_max
float64 pan_resolution             # one position step of the pan axis (rad)
float64 tilt_resolution            # one position step of the tilt axis (rad)
float64 pan_speed_max              # the unit's speed bounds (rad/s)
float64 tilt_speed_max
