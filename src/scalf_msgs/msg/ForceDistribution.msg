# Report of the stance force distribution QP (paper eq. 11), one per control tick.

uint8 STATUS_SOLVED = 0
uint8 STATUS_FALLBACK = 1          # the solve failed; the documented fallback was used
uint8 STATUS_NO_STANCE = 2         # flight: no stance foot, swing control only

std_msgs/Header header             # stamp: sim time; frame_id: the frame of the forces
uint8 status                       # one of STATUS_* [-]
uint8 num_stance                   # number of stance feet in the QP [-]
float64 solve_time                 # wall time of the QP solve [s]
uint32 iterations                  # solver iterations [-]
uint32 fallback_count              # fallbacks since start [-]
geometry_msgs/Wrench desired_wrench        # b of eq. 8, gravity included [N, N m]
geometry_msgs/Vector3[4] desired_force     # ground reaction force on each foot, zero in swing [N]
float64 residual_force             # norm of the force part of A x - b [N]
float64 residual_torque            # norm of the torque part of A x - b [N m]
