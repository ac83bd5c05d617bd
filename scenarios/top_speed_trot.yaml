name: top_speed_trot
description: >
  Paper §3.3: top speed of the trot at 1.5 Hz (the gait FSM's trot_step_frequency). The
  command steps 1 -> 2 -> 2.5 m/s (rate-limited by the FSM at 1 m/s^2); the mean forward
  speed is taken over 5 s once it has settled. Goal 2.2 m/s, paper 2.0 m/s.
paper: {section: "§3.3", figure: "text", claim: "trot 2.0 m/s at 1.5 Hz"}
world: flat
duration: 14.0
events:
  - {t: 0.5, gait: trot}
  - {t: 1.0, cmd_vel: {vx: 1.0}}
  - {t: 3.0, cmd_vel: {vx: 2.0}}
  - {t: 5.0, cmd_vel: {vx: 2.5}}
checks:
  min_mean_vx: {limit: 2.2, paper: 2.0, from: 9.0, to: 14.0}
  gait_at: {limit: trot, t: 13.5}
  no_fall: true
