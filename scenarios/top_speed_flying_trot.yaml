name: top_speed_flying_trot
description: >
  Paper §3.3: top speed of the flying trot. Trot at 1 m/s, flying trot requested at 4 s,
  then a 4 m/s command at 8 s (the FSM's flying-trot limit; rate-limited at 1 m/s^2, so it
  is reached at about 11 s); the mean forward speed is taken over 4 s once it has settled.
  Goal 3.5 m/s, paper 3.2 m/s.
paper: {section: "§3.3", figure: "text", claim: "flying trot 3.2 m/s"}
world: flat
duration: 17.0
events:
  - {t: 0.5, gait: trot}
  - {t: 1.0, cmd_vel: {vx: 1.0}}
  - {t: 4.0, gait: flying_trot}
  - {t: 8.0, cmd_vel: {vx: 4.0}}
checks:
  min_mean_vx: {limit: 3.5, paper: 3.2, from: 13.0, to: 17.0}
  gait_at: {limit: flying_trot, t: 16.5}
  min_flight_phases: {limit: 8, from: 13.0, to: 17.0}
  no_fall: true
