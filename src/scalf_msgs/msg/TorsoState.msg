# Estimated torso state beyond nav_msgs/Odometry (the estimator's own view; no ground truth).

uint8 FAULT_NONE = 0
uint8 FAULT_IMU_DROPOUT = 1        # bit: IMU samples missing or not finite
uint8 FAULT_CONTACT = 2            # bit: a contact flag disagrees with kinematics
uint8 FAULT_SLIP = 4               # bit: at least one stance foot slips

std_msgs/Header header             # stamp: sim time of the fused measurement; frame_id: odom
bool ready                         # the filter is initialised (first contact seen) [-]
bool[4] stance                     # feet used as stance measurements [-]
bool[4] slipping                   # stance foot detected slipping, de-weighted [-]
float64 height_above_ground        # torso height above the ground under it [m]
float64 terrain_pitch              # virtual slope from the stance feet, paper §2.3.5 [rad]
geometry_msgs/Vector3 velocity_body        # torso linear velocity in base_link [m/s]
uint8 faults                       # bitmask of FAULT_* [-]
