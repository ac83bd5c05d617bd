# Parameters of the sim bridge node (`ros2 run scalf_sim sim --ros-args --params-file ...`).
# Every entry is declared with a description and range in scalf_sim/sim_node.py.
/**:
  ros__parameters:
    world: flat              # flat | slope | rough | pendulum | block
    physics_rate: 1000.0     # [Hz], DESIGN §5: 1 kHz or faster
    control_rate: 500.0      # [Hz], DESIGN §5: 500 Hz or faster
    mode: lockstep           # lockstep (reproducible) | realtime (wall-clock pacing)
    command_timeout: 0.5     # [s] wall time without /joint_commands before joint damping
    resend_period: 0.2       # [s] re-send the current tick while waiting for a command
    damping_kd: 80.0         # [N m s/rad] safe behaviour: tau = -kd * qd
    disturbance_duration: 0.2  # [s] each /disturbance message pushes this long
    disturbance_max_force: 20000.0  # [N] larger pushes are rejected with one warning
    disturbance_max_torque: 5000.0  # [N m] larger push torques are rejected likewise
    disturbance_max_pending: 1000   # [-] pushes queued for later stamps; more are rejected
    imu_gyro_noise: 0.0      # [rad/s] std
    imu_accel_noise: 0.0     # [m/s^2] std
    imu_orientation_noise: 0.0  # [rad] std
    spawn: stand             # stand | crouch
    odom_frame: odom         # REP-105
    base_frame: base_link    # REP-105
