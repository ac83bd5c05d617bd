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
    command_reject_factor: 2.0  # [-] chosen: an effort beyond 2x the joint's torque limit
                             # is a broken controller: rejected, its tick damped (up to it
                             # the actuators saturate as usual)
    disturbance_duration: 0.2  # [s] each /disturbance message pushes this long
    disturbance_max_force: 20000.0  # [N] larger pushes are rejected with one warning
    disturbance_max_torque: 5000.0  # [N m] larger push torques are rejected likewise
    disturbance_max_pending: 1000   # [-] pushes queued for later stamps; more are rejected
    imu_gyro_noise: 0.0      # [rad/s] std
    imu_accel_noise: 0.0     # [m/s^2] std
    imu_gyro_bias: 0.0       # [rad/s] constant bias, each axis
    imu_accel_bias: 0.0      # [m/s^2] constant bias, each axis
    imu_orientation_noise: 0.0  # [rad] std
    spawn: stand             # stand | crouch
    spawn_drop: 0.02         # [m] feet above the ground at spawn: a short drop onto the legs
    # ideal (MuJoCo's true readings, torques applied at once) | realistic (the models of
    # scalf_sim.sensor_models / actuator_model / model_mismatch with the numbers below;
    # docs/sim_profiles.md). The imu_* noise above applies to ideal only.
    profile: ideal
    # Every number of the realistic profile, SI units; deg -> rad and ug -> m/s^2 (g0 =
    # 9.80665) converted here. "MTi-300": Movella MTi-300 AHRS datasheet (May 2023).
    # Densities N become per-sample std sigma = N sqrt(f_s), f_s = the control rate.
    realistic:
      # ---- IMU / AHRS (MTi-300)
      imu_gyro_noise_density: 1.7453e-4   # [rad/s/sqrt(Hz)] MTi-300: 0.01 deg/s/sqrt(Hz)
      imu_gyro_bias_stability: 4.8481e-5  # [rad/s] MTi-300: in-run bias stability 10 deg/h
      # chosen: the datasheet gives no correlation time; the Allan-deviation minimum of a
      # MEMS gyro lies at 10-1000 s [s]
      imu_gyro_bias_time_constant: 100.0
      # Xsens knowledge base "Bias repeatability of gyroscopes": turn-on to turn-on +-0.5
      # deg/s within a year (the AHRS estimates it; the rate output may keep it) [rad/s]
      imu_gyro_turn_on_bias: 8.7266e-3
      imu_accel_noise_density: 5.8840e-4  # [m/s^2/sqrt(Hz)] MTi-300: 60 ug/sqrt(Hz)
      imu_accel_bias_stability: 1.4710e-4  # [m/s^2] MTi-300: in-run bias stability 15 ug
      imu_accel_bias_time_constant: 100.0  # [s] chosen, as the gyro's
      imu_tilt_error: 3.4907e-3           # [rad] MTi-300: roll/pitch 0.2 deg RMS
      imu_tilt_error_time_constant: 5.0   # [s] chosen: AHRS errors wander over seconds
      imu_heading_error: 1.7453e-2        # [rad] MTi-300: heading 1 deg RMS
      imu_heading_error_time_constant: 30.0  # [s] chosen: magnetic heading varies slowly
      # chosen: the gyro's 10 deg/h, a heading the magnetometer does not hold (steel and
      # hydraulics near the sensor) integrates the z-gyro bias; one rate drawn per run [rad/s]
      imu_heading_drift_rate: 4.8481e-5
      # Xsens knowledge base "Timing of data streams onboard the MTi (10/100-series)": 1.19 ms
      # low-pass filter latency, plus ~0.65 ms to send a 60-byte message at 921.6 kbit/s
      # -> 1.8 ms, rounded to 2 physics steps [s]
      imu_delay: 0.002
      # ---- joint sensors
      # chosen: a 16-bit single-turn absolute encoder per joint, 2 pi / 2^16 (SCalf's
      # sensors are not published) [rad]
      encoder_resolution: 9.5874e-5
      # chosen: 0.5 % of the torque limit, the full-scale accuracy class of industrial
      # pressure transducers the cylinder force is computed from [-]
      effort_noise_fraction: 0.005
      # ---- foot contact from force sensing (force through joint torques / load cells)
      contact_force_noise_fraction: 0.03  # [-] chosen: 3 % of the load
      contact_force_noise_floor: 10.0     # [N] chosen: per axis, at no load
      contact_delay_ticks: 2              # [ticks] chosen: one of filtering, one of bus
      # chosen: 5 floor sigmas: a swing foot's noise (3 axes, 10 N) crosses it with p ~ 1e-5
      # per sample; 1 N (ideal) would flicker on noise alone [N]
      contact_threshold: 50.0
      # ---- hydraulic actuators
      # IIT DLS HyQReal: two cascaded first-order filters, tau 14-47 ms (as cited in issue
      # 17); one lag at the fast end [s]
      actuator_time_constant: 0.015
      actuator_delay_ticks: 1             # [ticks] issue 17: one control tick of transport
      # ---- model mismatch, drawn once per run from `seed`
      payload_mass_min: 0.0               # [kg] issue 17: payload 0-30 kg (10 % of 300 kg)
      payload_mass_max: 30.0              # [kg] issue 17, as above
      com_offset_max: 0.03                # [m] issue 17: torso COM offset up to 3 cm
      # chosen around robot.yaml's 0.8 (legged_gym randomises 0.5-1.25); used unless the
      # world's `friction` is set explicitly [-]
      friction_min: 0.6                   # [-]
      friction_max: 1.0                   # [-]
    odom_frame: odom         # REP-105
    base_frame: base_link    # REP-105
