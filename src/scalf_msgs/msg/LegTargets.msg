# Planner output (paper §2.2.2, eq. 2-6): swing foot targets and torso targets for the VMC.
# Foot targets are in each leg frame {O_i} (axes parallel to base_link). Leg order RF, LF, RH, LH.

std_msgs/Header header             # stamp: sim time; frame_id: base_link
bool[4] swing                      # the foot target applies (leg in swing) [-]
geometry_msgs/Point[4] foot_position       # foot target in the leg frame [m]
geometry_msgs/Vector3[4] foot_velocity     # foot velocity target in the leg frame [m/s]
float64 height                     # torso height target h_d, eq. 10 [m]
float64 height_rate                # torso height rate target, eq. 10 [m/s]
float64 vx                         # forward velocity target, yaw-aligned frame [m/s]
float64 vy                         # lateral velocity target, yaw-aligned frame [m/s]
float64 roll                       # roll target alpha_d, eq. 10 [rad]
float64 pitch                      # pitch target beta_d, eq. 10 [rad]
float64 yaw_rate                   # yaw rate target omega_d, eq. 10 [rad/s]
