# Gait state machine parameters (scalf_gait_fsm.gait_config.GaitFsmConfig, same names).
# ROS 2 parameter file (gait_fsm node: --params-file); the pure loader is
# scalf_gait_fsm.gait_config.load_gait_fsm_config(). SI units, REP-103 frames (z up).
# "paper" = Chen et al. 2019 (SCalf-III flying trot); "chosen" = the paper gives no value.
/**:
  ros__parameters:
    gravity: 9.81                    # |g| [m/s^2]; eq. 1 with z up (paper's g = -9.8)

    # --- eq. 1 timing per gait. Trot is the same method with H_p = H_to = 0 (§2.3.4).
    trot_step_frequency: 1.5         # f [Hz], paper §3.3 (trot 2 m/s at 1.5 Hz); t_stand =
                                     # 1/(2f) = 0.333 s ~ Table 2 T_s = 0.34 s
    flying_trot_step_frequency: 1.5  # f [Hz], chosen
    flying_trot_peak_height: 0.02    # H_p [m], Table 1 (>= H_to), chosen: t_sky = 0.109 s
    flying_trot_takeoff_height: 0.01  # H_to [m], Table 1 (>= 0), chosen: v_to = 0.44 m/s

    # --- cmd_vel limits per gait (stand: 0) [m/s, rad/s]. Paper §3.3: trot 2.0 m/s,
    # flying trot 3.2 m/s stable; §3.1 uses 0.1 m/s lateral, 0.1 rad/s yaw.
    trot_vx_max: 2.6                 # tuned (paper 2.0): docs/architecture.md §5, row 40
    trot_vx_min: -0.8                # chosen: walking backwards
    trot_vy_max: 0.3                 # chosen
    trot_wz_max: 0.5                 # chosen
    flying_trot_vx_max: 4.0          # tuned (paper 3.2): docs/architecture.md §5, row 40
    flying_trot_vx_min: -0.5         # chosen
    flying_trot_vy_max: 0.3          # chosen
    flying_trot_wz_max: 0.5          # chosen
    accel_vx: 1.0                    # [m/s^2] chosen: rate limit of the command
    accel_vy: 0.5                    # [m/s^2] chosen
    accel_wz: 1.0                    # [rad/s^2] chosen

    # --- state transitions merged with contact (§2.3.3)
    early_touchdown_phase: 0.6       # chosen: swing phase from which a contact is a touch-down
    early_liftoff_debounce: 0.03     # [s] chosen: stance contact lost this long -> swing
    late_touchdown_wait: 0.0         # [s] chosen: 0 = pure timer at the nominal touch-down
                                     # (paper); > 0 lets a swing leg wait for contact
    gain_ramp_time_touchdown: 0.05   # [s] chosen: linear swing -> stance gain ramp
    gain_ramp_time_liftoff: 0.05     # [s] chosen: linear stance -> swing gain ramp

    # --- start / stop
    stop_speed: 0.05                 # [m/s, rad/s] chosen: the robot stops below this

    # --- gait transition (§2.3.4, Fig. 6)
    transition_speed: 1.5            # [m/s] chosen: |(vx, vy)| reduced to this before a switch
    transition_settle_time: 0.2      # [s] chosen: held at the reduced speed
    time_accelerator: 1.5            # chosen: clock factor until the next pair touch-down
    theta_limp: 0.034                # theta_limp [rad], paper §3.3: pitch
    theta_limr: 0.026                # theta_limr [rad], paper §3.3: roll
    v_lim: 0.1                       # v_lim [m/s], paper §3.3: velocity fluctuation
    psi_limp: 0.15                   # psi_limp [rad], paper §3.3: terrain inclination
    steady_window: 2.0               # [s] chosen: window of the steady-trot conditions; the
                                     # fluctuations are of the one-cycle moving average (a
                                     # steady trot rolls more than theta_limr every stride:
                                     # docs/architecture.md §5, row 36)
    attitude_abs_limit: 0.2          # [rad] chosen: |roll|, |pitch| backstop; the switch-down
                                     # uses the deviation from the window mean against
                                     # theta_limp / theta_limr, so a steady slope < psi_limp
                                     # does not force trot
    safety_debounce: 0.02            # [s] chosen: unsafe this long -> flying trot to trot
    terrain_sensor_required: false   # chosen: no valid range reading ahead does not block
                                     # flying trot (the slope under the feet still counts)
    terrain_exit_immediate: true     # chosen: a terrain switch-down (inclination > psi_limp)
                                     # skips the speed reduction and switches at the next pair
                                     # touch-down (<= 0.24 s with the debounce): a 30 deg
                                     # ramp trips the condition 0.9 m before the front hips,
                                     # the Fig. 6 exit from 3.2 m/s takes 2.1 s, 4.6 m
                                     # (docs/architecture.md §5)
    safety_in_manual: true           # chosen: the safety switch-down applies to manual too

    # --- auto mode
    auto_up_speed: 1.8               # [m/s] chosen: trot -> flying trot above (trot max 2.0)
    auto_down_speed: 1.4             # [m/s] chosen: flying trot -> trot below (hysteresis)
    auto_stand_speed: 0.02           # [m/s, rad/s] chosen: command at rest
    auto_stand_delay: 1.0            # [s] chosen: at rest this long -> stand
    initial_request: "stand"         # stand | trot | flying_trot | auto

    # --- fall detection (scalf_gait_fsm.fall_monitor), from the estimate and the contact
    # flags; latched: the FSM stands, the VMC crouches and damps, until the operator calls
    # /gait_fsm/reset_fall (std_srvs/Trigger)
    fall_max_tilt: 0.9               # [rad] chosen: |roll| or |pitch| above (52 deg); the
                                     # 30 deg slope pitches the torso up to about 0.6 rad
    fall_min_height: 0.45            # [m] chosen: height above ground below (stand 0.81 m;
                                     # the crouched spawn is 0.55 m of leg)
    fall_unloaded_time: 0.5          # [s] chosen: no foot in contact longer (a planned
                                     # flight t_sky is 0.109 s)
    fall_max_speed: 10.0             # [m/s] chosen: an estimated speed above is a diverged
                                     # estimator (top speed 4 m/s)
    fall_confirm_time: 0.1           # [s] chosen: tilt, height and divergence held this long
    fall_reset_grace: 2.0            # [s] chosen: after a reset, height and unloaded feet are
                                     # not judged this long (the VMC's stand-up takes 1 s)

    # --- terrain ahead: the downward range sensor of §2.3.4 (b), /terrain_range
    # (scalf_gait_fsm.terrain_ahead.TerrainAheadConfig). The geometry must match the sim's
    # model (scalf_sim.mjcf: site "range"; checked by tests/unit/test_terrain_ahead.py).
    range_pitch: 0.5235987755982988  # [rad] paper §2.3.4 (b): 30 deg below the body x axis
    range_position_x: 0.705          # [m] base_link: the torso front face (robot.yaml torso
                                     # size x / 2 = 0.7) + 5 mm, as in scalf_sim.mjcf
    range_position_z: 0.0            # [m] base_link: at the torso centre height
    range_min: 0.05                  # [m] the sim's sensor_msgs/Range min_range
    range_max: 10.0                  # [m] the sim's sensor_msgs/Range max_range
    range_min_run: 0.3               # [m] chosen: a footprint nearer the front hips gives no
                                     # usable slope (flat ground: 1.56 m at H_s, pitch 0)
    range_hold_time: 0.1             # [s] chosen: the last valid slope ahead is kept over
                                     # invalid readings this long (50 ticks at 500 Hz)
    range_timeout: 0.01              # [s] chosen (node): the tick's /terrain_range is waited
                                     # for (by stamp, as the in-process harness reads it)
                                     # while the newest is at most this much older; else the
                                     # tick is stepped without one (5 ticks at 500 Hz)
