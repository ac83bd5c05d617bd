# SCalf-III VMC parameters (paper §2.3, eq. 10-13, Table 2). ROS 2 parameter file
# (`--params-file`); the pure loader is scalf_vmc.vmc_core.load_vmc_gains(). SI units.
# Each gain: "T2" = the paper's Table 2 starting value (units there are garbled), then the
# value chosen and why. Plant numbers used below (robot.yaml): total mass m = 300 kg;
# torso inertia about B 7.3 / 41.7 / 45.4 kg m^2, plus the legs (4 x 14 kg at ~0.3-0.55 m
# from B) gives roughly I_xx ~ 21, I_yy ~ 68, I_zz ~ 67 kg m^2. "zeta" = damping ratio
# d / (2 sqrt(k M)) of the resulting mass-spring-damper.
/**:
  ros__parameters:
    vmc:
      # QP frame: "yaw" = yaw-aligned frame H at B, z = world z (gravity along -z, friction
      # pyramid about world z: right on flat ground); "body" = the paper's eq. 9 in the
      # body frame (gravity terms from the estimated attitude, pyramid about body z).
      qp_frame: "yaw"

      torso:                  # eq. 10, torso virtual spring-damper, frame H
        # T2 k_x = 500 N/(m/s): the starting value. Tuned: 1000 halves the trot's lag behind
        # the command without the roll oscillation of 5000 (docs/architecture.md §5, row 17).
        k_x: 1000.0
        # T2 gives no k_y; same as k_x.
        k_y: 1000.0
        # T2 k_xdot = 10000, k_ydot = 20000 "N/m" (garbled; as written 10-32 kN at
        # 1-3.2 m/s). A small feed-forward covers what the massless-leg model misses (swing
        # leg reaction, leg inertia): 150 N/(m/s) brings the mean trot speed to the command
        # (docs/architecture.md §5, row 18).
        k_fx: 150.0
        k_fy: 150.0
        # T2 k_z = 80000 N/m. Kept: sqrt(k_z / m) = 16.3 rad/s (2.6 Hz) vertical mode.
        k_z: 80000.0
        # eq. 10 reuses k_z here (OCR). Critical damping 2 sqrt(k_z m) = 9.8e3 N s/m - very
        # close to T2's stray "10000" entry, which is probably this gain. Chosen 8000:
        # zeta = 0.82, "critical-ish" with a little less dissipation on landing.
        d_z: 8000.0
        # T2 k_alpha = 20000 "N/m" -> N m/rad. Kept: sqrt(20000 / 21) = 31 rad/s roll mode.
        k_alpha: 20000.0
        # eq. 10 reuses k_alpha. Chosen 1000 N m s/rad: zeta = 1000 / (2 sqrt(20000 * 21))
        # = 0.77.
        d_alpha: 1000.0
        # T2 gives no k_beta. Chosen 40000 N m/rad: sqrt(40000 / 68) = 24 rad/s pitch mode,
        # a bit slower than roll (pitch has the long 1.1 m support base, so the torque is
        # cheap, but the planned pitch follows slopes, §2.3.5, and should not jerk).
        k_beta: 40000.0
        # Chosen 2500 N m s/rad: zeta = 2500 / (2 sqrt(40000 * 68)) = 0.76.
        d_beta: 2500.0
        # T2 gives no k_omega. Chosen 2000 N m/(rad/s): I_zz / k = 34 ms yaw-rate time
        # constant; 0.1 rad/s error (§3.1 command) -> 200 N m, far below the ~1 kN m a trot
        # pair can apply within friction.
        k_omega: 2000.0
        # Not in eq. 10: an integral of the horizontal velocity error (clamped to i_max,
        # integrated while a foot is in stance), against the static velocity error the paper
        # reports (§3.1, Fig. 8). It drives the ESTIMATED velocity to the command, so it
        # needs an unbiased estimate (the estimator models the foot-sphere rolling). It
        # removes the trot's static speed deficit (docs/architecture.md §5, row 20).
        # 500 N/m with k_x = 1000 N/(m/s): 2 s integral time. [N/m], [N/m], [N]
        k_ix: 500.0
        k_iy: 500.0
        i_max: 300.0
        # Not in eq. 10 either: an integral of the yaw-rate error. Without it the flying
        # trot turns a little slower than commanded, so the "8"'s timed reversal comes late
        # (docs/architecture.md §5, row 21). 1000 N m/rad: 2 s integral time with k_omega.
        # [N m/rad], [N m]
        k_iomega: 1000.0
        i_max_yaw: 200.0

      qp:                     # eq. 11
        # T2 S = diag{10, 10, 200, 10, 10, 10}. Kept: vertical force tracking first.
        s_diag: [10.0, 10.0, 200.0, 10.0, 10.0, 10.0]
        # T2 W = diag{0.1 x 6} (two feet); here per foot (f_x, f_y, f_z), applied to every
        # stance foot. Kept: the force shrink W/S is 5e-4 on f_z, 1e-2 on f_x, f_y.
        w_diag: [0.1, 0.1, 0.1]
        # Paper: mu of the cone, value not given. robot.yaml friction = 0.8; a pyramid
        # |f_x|, |f_y| <= mu f_z inscribed in that cone needs mu <= 0.8 / sqrt(2) = 0.566.
        # Chosen 0.55 (inscribed, small margin).
        mu: 0.55
        # Paper: f_z >= 0. Chosen 10 N: keeps a stance foot loaded (its tangential force is
        # then allowed and the foot is never commanded to hover); 1.4 % of the stand load.
        f_min: 10.0
        # Not in the paper. Chosen 6000 N: flying-trot peak of a stance-pair foot is about
        # pi/2 x 1.25 m g = 5.8 kN; the knee torque limit 1400 N m over the 0.238 m stand
        # moment arm allows 5.9 kN.
        f_max: 6000.0
        # Solver internals: forces solved in kN for conditioning; tolerance 1e-6 kN = 1 mN.
        force_scale: 1000.0
        eps_abs: 1.0e-6
        # The cap bounds a bad tick (fallback after it); warm solves need far fewer
        # (docs/architecture.md §5, "QP history").
        max_iter: 200
        # Reuse the last good solution for at most 10 ticks (20 ms at 500 Hz), then the
        # static pinv split clipped into the cone.
        fallback_hold_ticks: 10

      # eq. 12 swing spring-damper, leg frame (x, y, z). T2 gives none. Leg 14 kg: effective
      # foot mass ~4 kg in x (leg about the hip pitch), ~6 kg in y (leg about the roll axis),
      # ~2.5 kg in z (shank about the knee). k_p 5000 N/m in x: ~2 cm lag at the ~24 m/s^2
      # peak swing acceleration of a 0.66 m / 0.33 s stride, 35 rad/s; z stiffer (8000) so
      # the leg weight sags < 2 cm. k_d for zeta ~0.7-0.8 on those masses.
      swing_kp: [5000.0, 5000.0, 8000.0]
      swing_kd: [200.0, 250.0, 200.0]
      # Leg spring in stance. Chosen 0: a stance leg is pure force control; its stiffness
      # is the torso virtual model (k_z etc.) distributed by the QP. §2.3.3's "stance
      # stiffness" ramp is the foot's QP force capacity going 0 -> 1 (f_z range f_min ->
      # f_max) while this spring fades out.
      stance_kp: [0.0, 0.0, 0.0]
      stance_kd: [0.0, 0.0, 0.0]
      # §2.3.3 ramp times (no values in the paper). Touch-down 50 ms (25 ticks at 500 Hz):
      # short against a 0.3 s stance. Lift-off 30 ms: the swing spring takes over quickly
      # so the foot is retracted on time.
      touchdown_ramp_time: 0.05
      liftoff_ramp_time: 0.03
      # Not in the paper: in a stand (4 stance feet, no swing targets) the velocity target
      # gets k_c * (support centre - B) in frame H, so a push does not leave the torso
      # hanging off its feet (docs/architecture.md §5, row 24).
      # k_c = 2 /s with k_x = 500: position mode 1.8 rad/s, zeta 0.46. [1/s]
      stand_center_gain: 2.0
      # Not in the paper: on a slope the QP ("yaw" frame) is solved in the terrain frame (z
      # along the ground normal from /torso_state.terrain_pitch, less this deadband), so the
      # friction pyramid is about the normal the feet push on. With the pyramid about world z
      # a 30 deg down ramp let the QP ask a rear foot for more braking force than friction
      # gives (docs/architecture.md §5, row 30). The deadband keeps flat-ground runs on
      # world z. [rad]; < 0 off
      terrain_cone_deadband: 0.05
      # On the slope the pyramid widens along it and narrows across it, from (mu, mu) to
      # (terrain_mu_x, terrain_mu_y) over terrain_mu_blend of slope beyond the deadband:
      # climbing 30 deg needs |f_x| / f_z >= tan 30 = 0.577 in the terrain frame, more than
      # the square pyramid's 0.55. 0.74 / 0.28 is inscribed in the 0.8 cone (0.791); chosen
      # on slope_30deg (docs/architecture.md §5, row 30).
      terrain_mu_x: 0.74
      terrain_mu_y: 0.28
      terrain_mu_blend: 0.15
      # Not in the paper: a lead filter (1 + T s) / (1 + a T s) on the torque commands
      # against the hydraulic actuators' torque lag (scalf_vmc/actuator_comp.py). T is the
      # actuators' nominal time constant, a property of the valves (IIT DLS's HyQReal
      # model: 14-47 ms), never the simulator's value. Off (0) for now: it lets the
      # realistic robot trot at 2.5 m/s but makes the ideal one fall on the slope
      # (docs/sim_profiles.md, "Actuator lag"). a = 0.2: high-frequency gain at most 5.
      # [s], [-]; T = 0 turns it off.
      actuator_lead_time: 0.0
      actuator_lead_ratio: 0.2
      # Not in the paper: a torque loop on the measured joint effort (/joint_states.effort;
      # scalf_vmc/actuator_comp.py), u = tau + K (tau - effort), K by the leg's stance flag.
      # It speeds a lagging actuator up from time constant T to about T / (1 + K). A
      # perfect torque source reads back its last command, which puts the loop's pole at -K,
      # so K must stay below 1 on an actuator without lag. [-], [-]; 0 = off
      torque_loop_gain_stance: 0.0
      torque_loop_gain_swing: 0.0

    # The node's own, not VmcGains (declared with their ranges in vmc_node.py; the in-process
    # harness reads them here, VmcNodeParams): the joint PD hold before the estimator is
    # ready (scalf_vmc.bridge.StandSupervisor), the fall behaviour's soft PD toward the
    # crouch pose, and the joint PD stand-up ramp after a fall reset or a restart
    # (FallResponse).
    prestart_kp: 3000.0      # [N m/rad]
    prestart_kd: 80.0        # [N m s/rad]
    fall_kp: 300.0           # [N m/rad]
    fall_kd: 150.0           # [N m s/rad]
    standup_time: 1.0        # [s, sim]
