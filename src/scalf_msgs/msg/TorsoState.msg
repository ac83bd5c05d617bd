# Estimated torso state: the /odom estimate in a compact form (controllers read this topic;
# nav_msgs/Odometry costs 3x more to deserialize in rclpy) plus what Odometry cannot hold.
# The estimator's own view; no ground truth.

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
float64[3] position                # torso position in odom (= /odom pose) [m]
float64[4] orientation             # base_link in odom, (x, y, z, w) like geometry_msgs [-]
geometry_msgs/Vector3 velocity_body        # torso linear velocity in base_link [m/s]
float64[3] angular_velocity        # torso angular velocity in base_link [rad/s]
uint8 faults                       # bitmask of FAULT_* [-]
