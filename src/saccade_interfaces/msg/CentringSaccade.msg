# One saccade of a centring request: the first one, or a correction after re-detecting the target.
# States in radians (REP 103: positive pan turns left, positive tilt turns up); errors are the
# centring error of eq. 2, the norm of the sum of the target's left and right centred pixels, in px.
float64 start_pan                  # state before the move, pan (rad)
float64 start_tilt                 # state before the move, tilt (rad)
float64 target_pan                 # commanded state, pan (rad)
float64 target_tilt                # commanded state, tilt (rad)
float64 reached_pan                # state measured after the move settled, pan (rad)
float64 reached_tilt               # state measured after the move settled, tilt (rad)
float32 predicted_error            # error the planner predicted at the commanded state (px); NaN for a baseline
float32 achieved_error             # error measured on the re-detected target (px); NaN when lost or not verified
bool redetected                    # the target was found again after this saccade
bool partial                       # a step towards a target beyond what the model can predict
string message                     # the plan and the re-detection, in words
float32 search_s                   # time of the minimum search that planned it (s)
float32 move_s                     # from the command until the head reported the move settled (s)
float32 capture_s                  # from then until a stereo pair taken after the move arrived (s); 0 when not verified
float32 detect_s                   # SIFT on that pair and the re-detection (s)
