# Hand-written notes merged into docs/results.md by scripts/results.sh ({scenario: text}).
# They explain the numbers of the latest runs: update them when the numbers change.
eight_shape: >
  Fails: the torso crosses the start x at the end of the 8 with y = +0.255 m, 0.155 m short
  of the 0.10 m goal and 0.016 m worse than the paper's -0.239 m. Not the estimator (the
  paper's main suspect): /odom agrees with ground truth within 5.7 cm over the whole 8 and
  its mean velocities match ground truth within 0.002 m/s per circle. It is the controller's
  lateral velocity tracking while turning: in the first, anticlockwise circle (vy +0.1 m/s,
  yaw +0.1 rad/s) the robot makes vy +0.041 m/s (59 % short), in the second, clockwise one
  -0.104 m/s; forward speed (0.501 m/s) and yaw rate (0.0975 / -0.0999 rad/s) track. The
  too-small first circle leaves the robot about 0.2 m to the left (0.21 m in the in-process
  harness), which the second does not undo. In-process harness, 25 s flying trots from a
  stand (mean after 8 s): vy command 0.1 alone gives 0.075 / -0.078 m/s; yaw 0.1 rad/s
  alone drifts outward, vy -0.039 / +0.037 m/s; both give +0.044 / -0.045 m/s, so the stack
  is mirror-symmetric and the second circle's -0.104 m/s comes from the history of the
  first (not explained yet). With the VMC's velocity integral switched off (i_max ~ 0) the
  combined command gives vy 0.072 m/s (vx drops to 0.476 m/s); raising i_max to 1500 N
  changes nothing, so the integral is not saturating but working against the lateral
  motion in a turn: that, and a centripetal feed-forward (m v wz = 15 N here), are where to
  look next. The reversal is timed at 65.3 s, when the torso is back at its start x (the
  crossing time measured in the in-process harness; the paper reverses by timer and body
  position), so the commanded path plotted (the integrated /cmd_vel) does not close: the
  robot turns a little slower (0.0975 rad/s) than commanded.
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
  30 deg up and down passes at a 0.3 m/s command (the robot climbs at about 0.2 m/s; the
  torso pitch reached -21 deg on the way up and +29 deg on the way down, and the roll once
  17.7 deg on the way down: not a comfortable margin). Faster fails:
  at 0.6 m/s the front feet stub the ramp at its foot, the robot stalls and rolls over
  (in-process harness: the same with k_terrain_pitch 1.0, swing height 0.25 m,
  k_swing_pitch 1.0 or late_touchdown_wait 0.1 s); 25 deg and 20 deg pass at 0.6 m/s. No
  parameter was changed for this run.
top_speed_trot: >
  2.50 m/s at the 2.5 m/s command, 25 % above the paper's 2.0 m/s at 1.5 Hz. The gait FSM
  clamps the trot command at trot_vx_max 2.6 m/s. An earlier in-process measurement gave
  2.43 m/s for the same command (not investigated: different windows and event timing).
top_speed_flying_trot: >
  3.80 m/s at the 4.0 m/s command (the FSM's flying_trot_vx_max), 19 % above the paper's
  3.2 m/s. A 4.5 m/s command fell in the in-process harness, so 4.0 is the limit.
transitions: >
  Trot -> flying trot -> trot on manual requests, flight phases only in flying trot (Fig. 11
  shape: see the foot-force plot with the 2 s zoom), 3.3 m/s at the 3.2 m/s command.
