# Contact state of the four feet, measured by the robot (sim: MuJoCo contacts).
# Leg order is the paper's (§2.1): RF, LF, RH, LH.

uint8 RF = 0
uint8 LF = 1
uint8 RH = 2
uint8 LH = 3
uint8 NUM_LEGS = 4

std_msgs/Header header             # stamp: sim time of the measurement; frame_id: odom
bool[4] contact                    # foot touches the ground [-]
geometry_msgs/Vector3[4] force     # ground reaction force on the foot, in header.frame_id [N]
