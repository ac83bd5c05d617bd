# Output of the gait state machine (paper §2.2.1, §2.3.3, §2.3.4), at the control rate.
# Leg order RF, LF, RH, LH. G1 = {LF, RH}, G2 = {RF, LH}.

uint8 STAND = 0
uint8 TROT = 1
uint8 FLYING_TROT = 2
uint8 AUTO = 3                     # only in `requested`

std_msgs/Header header             # stamp: sim time
uint8 gait                         # active gait: STAND, TROT or FLYING_TROT [-]
uint8 requested                    # last accepted request, may be AUTO [-]
float64 step_frequency             # f [Hz]
float64 t_stand                    # stance time, eq. 1 [s]
float64 t_swing                    # swing time, eq. 1 [s]
float64 t_sky                      # flight (vacant) time, eq. 1 [s]
float64 v_takeoff                  # planned torso vertical velocity at take-off, eq. 1 [m/s]
float64 v_touchdown                # planned torso vertical velocity at touch-down, eq. 1 [m/s]
float64 cycle_phase                # phase of the gait cycle in [0, 1) [-]
bool[4] stance                     # leg is in stance (true) or swing (false) [-]
float64[4] leg_phase               # phase within the leg's current stance or swing, [0, 1] [-]
float64[4] gain_ramp               # 0 = swing gains, 1 = stance gains, linear ramp (§2.3.3) [-]
bool transition_in_progress        # a gait transition is running (§2.3.4) [-]
string transition_reason           # why the last transition or refusal happened [-]
geometry_msgs/Twist cmd_vel        # velocity command after clamping and rate limiting [m/s, rad/s]
bool fallen                        # a fall is detected and latched (gait STAND; the VMC crouches and damps) until /gait_fsm/reset_fall [-]
string fall_reason                 # what detected the fall, empty when not fallen [-]
