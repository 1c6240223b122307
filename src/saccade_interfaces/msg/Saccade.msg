# One executed saccade: an exploratory move of the learner or a centring move of the controller.
std_msgs/Header header            # stamp: when the move was commanded; frame_id: the PTU base frame

uint8 KIND_EXPLORE=0
uint8 KIND_CENTER=1
uint8 kind                        # KIND_EXPLORE or KIND_CENTER

builtin_interfaces/Time start_stamp    # stamp of the stereo pair captured before the move
builtin_interfaces/Time end_stamp      # stamp of the stereo pair captured after the move settled

float64 start_pan                 # state s(t), pan (rad) (REP 103: positive turns left)
float64 start_tilt                # state s(t), tilt (rad)
float64 target_pan                # commanded state s(t+1), pan (rad)
float64 target_tilt               # commanded state s(t+1), tilt (rad)
float64 reached_pan               # state measured after the move settled, pan (rad)
float64 reached_tilt              # state measured after the move settled, tilt (rad)

saccade_interfaces/MotionVector[] motion_vectors   # correspondences matched across the move that the move explains
uint32 rejected_vectors           # correspondences matched but not explained by the move (things moving on their own,
                                  # parts fixed to the head, false matches): left out of motion_vectors

float32 predicted_error           # centring error eq. 2 the model predicted for the target (px); NaN for exploration
float32 achieved_error            # centring error eq. 2 measured after the move (px); NaN if not measured
bool success                      # exploration: samples kept; centring: feature re-detected and verified
string message                    # human-readable outcome
