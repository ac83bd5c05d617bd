# Planner parameters (scalf_planner.planner_core.PlannerConfig, same names).
# ROS 2 parameter file (planner node: --params-file); the pure loader is
# scalf_planner.planner_core.load_planner_config(). SI units, REP-103 frames (z up).
# Robot geometry (hips, H_s, L_s, g) comes from scalf_description's robot.yaml.
# "paper" = Chen et al. 2019; "chosen" = the paper gives no value (starting values, tune).
/**:
  ros__parameters:
    # --- z key points, eq. 3-5 (with the OCR errata of DESIGN.md §3)
    swing_height: 0.15          # H_sh [m], Table 1 (>= 0); Table 2 "H = 0.15 m"
    lambda_0: -0.1              # lambda_0, Table 2: touch-down foot velocity = lambda_0 v_td
    lambda_1: 0.6               # lambda_1, Table 2: lift / drop split of the swing time
    lambda_2: -1.0              # lambda_2 (paper: "minus"), chosen: withdrawal end velocity
                                # = lambda_2 v_z1 = +v_to (upward)
    lambda_3: -3.0              # lambda_3 (paper: "minus"), chosen: withdrawal acceleration
                                # -lambda_3 g = 3 g relative, +2 g in the world (needs < -1)

    # --- Raibert foot placement, eq. 2 (x and y), yaw rate as omega x hip position
    # eq. 2 puts the desired velocity in the feed-forward term (x_d T_f / 2); the placement
    # then moves the foot toward the command only if k_xv > T_f / 2 = 0.167 s (at 1.5 Hz;
    # docs/architecture.md §5, row 7). In Raibert's own form (measured velocity in the
    # first term) 0.25 is a feedback gain of 0.083 s.
    k_xv: 0.25                  # k_xv [s], tuned (row 7)
    k_yv: 0.35                  # k_yv [s], tuned (row 7)
    k_xi: 0.0                   # not in the paper: placement integral gain in x [-] (off:
                                # the VMC's velocity integral removes the x error)
    k_yi: 0.5                   # not in the paper: placement integral gain in y [-]: the
                                # foot steps by k_yi * integral of (vy - vy_d); it removes
                                # the lateral error in turns (the "8", docs/results.md)
    placement_integral_max: 0.05  # [m] limit of each integral placement offset
    placement_integral_band: 0.08  # [m/s] integrate only while |v - v_d| is below this: a
                                # push is eq. 2's job (a wider band wound up in the
                                # pendulum strike: docs/architecture.md §5, row 8)
    k_centripetal: 1.0          # not in the paper: the foot placement of a turn, (H_s / g)
                                # v_d x w_d (the ground's centripetal force) [-]: 1 is the
                                # inverted pendulum's value (issue 21 item 6); 0 = off
    raibert_time: "stance"      # T_f of eq. 2: "stance" = t_stand (symmetric stance sweep,
                                # Raibert) or "swing" = t_swing (paper's wording)
    placement_freeze_phase: 0.8  # chosen: swing phase after which the target is frozen
    max_step_x: 0.35            # [m] chosen: |touch-down x - neutral|, joint range margin
    max_step_y: 0.20            # [m] chosen: |touch-down y - neutral|

    # --- terrain adaptation, §2.3.5
    k_terrain_pitch: 0.7        # chosen: torso pitch target / virtual slope pitch
    terrain_pitch_max: 0.55     # [rad] chosen: limit of the torso pitch target (31 deg)
    terrain_filter_time: 0.3    # [s] chosen: first-order filter of the slope estimate
    terrain_min_dx: 0.5         # [m] chosen: stance feet x spread needed (hips 1.1 m apart)
    k_swing_pitch: 0.6          # chosen: swing x offset = k |L_s| sin(IMU pitch); 1 = feet
                                # placed plumb under the hips
