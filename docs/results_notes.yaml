# Hand-written notes merged into docs/results.md by scripts/results.sh ({scenario: text}).
# They explain the numbers of the latest runs: update them when the numbers change.
eight_shape: >
  Fails: the torso crosses the start x at the end of the 8 with y = 0.182 m (goal 0.10 m,
  paper -0.239 m). The second circle starts "by timer and body position", as the paper's:
  not before 80 % of one commanded circle, at the first estimated pose (/odom) back at the
  start x moving +x; in this run at 64.01 s. The circles track (segment means, ground
  truth): vy +0.098 / -0.097 m/s for +-0.1 and yaw rate 0.0996 / -0.0990 rad/s for +-0.1.
  Earlier results reversed by timer alone, one commanded circle (2 pi / 0.1 = 62.83 s) after
  the first command, and returned within 0.040 m; a variant of that 8 with another start
  closed at 0.19 m (issue 17), so the figure depended on where the timer put the second
  circle's start. What makes the return 0.17 m with the pose-triggered reversal is not
  measured yet. Two controller terms that are not in the paper act here (docs/architecture.md
  §5): an integral in the foot placement (planner k_yi 0.5, only within 0.08 m/s of the
  command, at most 0.05 m) and an integral of the yaw-rate error in the VMC (k_iomega
  1000 N m/rad); before them the first circle made vy +0.041 m/s for +0.1.
  Realistic profile (session 17, after the footholds moved to the contact sensor's flag):
  returns 0.594 m and 0.863 m for seeds 0 and 1 (seed 1 also falls by ground truth), seed 2
  falls. Session 15: none passed. Returns 0.914 m and
  0.865 m off for seeds 0 and 1; seed 2 rolls over at 60.65 s (the FSM detects it: tilt);
  seed 1 fails no_fall by ground truth with no fall detected by the FSM, not looked into.
pendulum_impact: >
  Recovery 1.4 s against the paper's about 4 s, and a 5.8 deg tilt against about 10 deg
  (same 60 kg mass and 1.4 m pivot; the paper gives no release angle, ours is 60 deg, which
  gives the torso about 0.65 m/s of lateral speed). The strike makes the gait FSM fall back
  to trot for safety (roll deviation above theta_limr) about 0.7 s after the impact; it
  returns to flying trot about 2 s later, so recovery happens in trot, as §2.3.4 prescribes.
  The robot runs the flying trot in place (the paper does not give its speed); the showcase
  scenario strikes it at 2.5 m/s. The tilt differs by a few hundredths of a degree between
  runs (the gait requests land within a few ticks of their time), the recovery time did not.
slope_30deg: >
  Session 5: passes at 11.545 m with /gait_state and /leg_targets transient local (the
  in-process harness: 11.548 m). With every lockstep topic transient local (0ccb909 to
  9ec582d) the robot fell on the down ramp at 33.5 s (10.14 m, 87 QP fallbacks); why the
  sensor hops changed the run is not explained yet (docs/robustness.md, "Late matches").
  Every row of this table now comes from one `scripts/results.sh --run` of 2026-12-24 (main
  after 1f44930): the slope passes over ROS at 11.522 m, as session 7 measured after its
  QoS change.
  Before session 5: 30 deg up and down passed at a 0.3 m/s command, to x = 11.56 m. Until session 3 it passed
  here only narrowly: the in-process harness fell on the down ramp at 0.25, 0.3 and 0.35 m/s
  (measured again in session 3: fell at 32.3 s, x = 9.7 m, at 0.3 m/s). The QP's friction
  pyramid was about world z. On the 30 deg descent it asked the rear stance foot for a
  braking force 1.2 times its normal load: that foot slipped, the robot ran away (1.2 m/s)
  and rolled over. The QP now works in the terrain frame from the estimator's terrain_pitch,
  with a pyramid that widens along the slope (mu 0.74 x 0.28, inscribed in the 0.8 cone;
  docs/architecture.md §5). With it the harness passes at all three speeds. The same
  pyramid about the normal with mu 0.72 x 0.30 fell at two of the three, so the margin is
  still not wide. Faster still fails: at 0.6 m/s the front feet stub the ramp at its foot
  and the robot rolls over at 7 s (in-process harness, also with the terrain pyramid).
  25 deg passes at 0.6 m/s.
  Realistic profile (session 17, after the footholds moved to the contact sensor's flag):
  seed 0 passes (11.235 m, no fall); seeds 1 and 2 end past 11 m and fall. Session 15:
  every seed ended past 11 m
  (11.18, 13.22, 12.17 m) but rolls over at 32.3-33.7 s, on the way down (FSM: tilt), so
  every seed fails no_fall.
top_speed_trot: >
  2.50 m/s at the 2.5 m/s command, 25 % above the paper's 2.0 m/s at 1.5 Hz. The gait FSM
  clamps the trot command at trot_vx_max 2.6 m/s. An earlier in-process measurement gave
  2.43 m/s for the same command (not investigated: different windows and event timing).
  Realistic profile (in-process, seeds 0 1 2, sessions 15 and 17): every seed falls,
  the 15 ms torque lag is what breaks it (docs/sim_profiles.md, "Actuator lag"); with the VMC's
  lead filter seed 0 trotted at 2.500 m/s there, but the filter is off because it makes the
  ideal robot fall on the slope.
top_speed_flying_trot: >
  3.82 m/s at the 4.0 m/s command (the FSM's flying_trot_vx_max), 19 % above the paper's
  3.2 m/s. A 4.5 m/s command fell in the in-process harness, so 4.0 is the limit.
  Realistic profile (in-process, seeds 0 1 2): session 17, seeds 0 and 1 fall and seed 2
  falls back to trot (2.36 m/s); session 15, seed 0 fell at 12.87 s, seeds 1 and 2 fell back
  to trot and reached 2.14 and 2.29 m/s (docs/sim_profiles.md, "What breaks
  the realistic flying trot at top speed").
transitions: >
  Trot -> flying trot -> trot on manual requests, flight phases only in flying trot (Fig. 11
  shape: see the foot-force plot with the 2 s zoom), 3.3 m/s at the 3.2 m/s command.
