# Parameters of the torso state estimator (scalf_estimator, EstimatorCore).
# ROS 2 params file: `ros2 run scalf_estimator estimator --ros-args --params-file <this>`;
# the pure loader scalf_estimator.estimator_config.load_estimator_config() reads it too.
# Every key is a field of EstimatorConfig (unknown keys are an error) but the node's own at
# the end (EstimatorNodeParams). Gravity and the foot radius come from
# scalf_description/config/robot.yaml, not from here.
# Noise values are standard deviations; "/sqrt(Hz)" ones are continuous-time densities
# (variance per step = value^2 * dt), the others are per-sample (500 Hz control tick).
/**:
  ros__parameters:
    # ---- process noise
    # accel_noise: the sim's 0.2 m/s^2 per 2 ms sample is 0.009 m/s^2/sqrt(Hz); twice that
    # keeps the vertical motion the IMU's over a flight and a touch-down (legs: compliant)
    accel_noise: 0.02                # IMU acceleration white noise + margin [m/s^2/sqrt(Hz)]
    position_process_noise: 0.002    # extra torso position random walk [m/sqrt(s)]
    foot_stance_process_noise: 0.01  # stance foot random walk, x and y (rolling) [m/sqrt(s)]
    foot_stance_process_noise_z: 0.03  # ... z: sinks into a compliant ground [m/sqrt(s)]
    foot_swing_process_noise: 10.0   # swing / slipping foot: follows nothing [m/sqrt(s)]
    # ---- measurement noise
    foot_position_meas_noise: 0.01   # foot position from kinematics, per axis [m]
    foot_velocity_meas_noise: 0.1    # torso velocity from a stance leg, x and y [m/s]
    foot_velocity_meas_noise_z: 1.0  # ... z: foot sinks / springs back at up to 2 m/s [m/s]
    foot_height_meas_noise: 0.2      # stance foot on the flat-ish ground plane (weak) [m]
    # a foot leaves the ground at the height where it touched it down (the ground's
    # compression is gone by then); 0 switches the lift-off measurement off
    foot_liftoff_height_meas_noise: 0.002  # foot at lift-off vs its touch-down height [m]
    # ---- contact trust
    low_trust_inflation: 100.0       # noise x (1 + (1 - trust) * this) for stance feet [-]
    stance_trust_min: 0.1            # trust below this: the foot is a swing foot [-]
    touchdown_ramp_time: 0.02        # trust ramps 0 -> 1 over this after touch-down [s]
    foothold_trust_min: 0.5          # trust before a touch-down point is a foothold [-]
    foot_rolling: true               # stance foot spheres roll: centre moves at w x r n [-]
    # ---- slip detection (chi-square gate: each stance leg's velocity vs the other legs')
    slip_detection: true             # false disables the gate (testing) [-]
    slip_velocity_noise: 0.05        # spread of a holding foot's velocity, per axis [m/s]
    slip_chi2_gate: 16.27            # 3 dof, p = 0.001: 2 feet flag above ~0.29 m/s, 4 ~0.23 [-]
    slip_clear_time: 0.02            # a slip flag clears after passing the gate this long [s]
    slip_reference_time_constant: 0.1  # IMU/estimate complementary reference, picks culprit [s]
    height_gate: 0.1                 # no height measurement this far off the plane [m]
    contact_fault_distance: 0.1      # contact claimed, foot this far from touch-down: fault [m]
    # ---- IMU sample validation and dropout
    imu_max_hold_time: 0.05          # hold the last good acceleration at most this long [s]
    imu_fault_accel_noise: 5.0       # acceleration noise after that (legs carry v) [m/s^2/sqrt(Hz)]
    # legs vs IMU: a disagreement on the torso displacement (leaky integral of the velocity
    # difference) beyond what a foot can sink means the IMU prediction missed an impact
    imu_leg_mismatch_distance: 0.025  # above this: acceleration noise as in a fault [m]
    imu_leg_mismatch_time_constant: 0.1  # leak of the displacement disagreement [s]
    imu_quat_norm_tol: 0.1           # reject a quaternion with | |q| - 1 | above this [-]
    imu_accel_max: 300.0             # reject a specific-force component above this [m/s^2]
    imu_gyro_max: 40.0               # reject a rate component above this [rad/s]
    gyro_bias: [0.0, 0.0, 0.0]       # subtracted from the gyro, body frame [rad/s]
    accel_bias: [0.0, 0.0, 0.0]      # subtracted from the accelerometer, body frame [m/s^2]
    imu_position_body: [0.0, 0.0, 0.0]  # IMU in base_link, axes aligned; centripetal only [m]
    # ---- attitude (complementary filter: gyro integration + pull to the IMU quaternion)
    attitude_time_constant: 0.2      # pull time constant; 0 = raw IMU quaternion [s]
    attitude_reset_angle: 0.2        # IMU quaternion this far off the estimate: outlier [rad]
    attitude_reset_time: 0.2         # ... for this long: re-initialise from the IMU's [s]
    # ---- start-up
    min_stance_feet_ready: 2         # stance feet needed before the filter starts [-]
    ground_height_init: 0.0          # odom z of the ground under the start pose [m]
    initial_velocity_std: 0.5        # velocity uncertainty at start [m/s]
    startup_velocity_time_constant: 0.5  # leak, IMU velocity integral until ready; 0: v=0 [s]
    initial_position_std: 0.001      # position uncertainty at start [m]
    # ---- terrain (virtual slope, paper §2.3.5)
    ground_blend_time: 0.02          # new footholds' ground step blended over this; 0: step [s]
    terrain_time_constant: 0.1       # first-order low-pass of the slope [s]
    terrain_prior_weight: 0.001      # ridge pull of the fitted slope to the filtered one [m^2]
    terrain_roll_prior_ratio: 10.0   # ridge across / along heading (2 feet: pitch line) [-]
    # ---- timing
    dt_max: 0.2                      # longer steps (a clock jump) are clamped to this [s]
    # ---- the node's own, not EstimatorConfig: the contacts before the core
    # (scalf_estimator.contacts), declared with their ranges in estimator_node.py; the
    # in-process harness reads them here (EstimatorNodeParams)
    contact_debounce_ticks: 3        # a contact counts after this many consecutive ticks [-]
    trust_force_low: 30.0            # a contact below this normal load is not trusted [N]
    trust_force_high: 150.0          # full contact trust above this normal load [N]
