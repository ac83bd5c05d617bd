name: rough_trot
description: >
  Trot over rough ground (not in the paper): a seeded heightfield of 0-4 cm bumps, smoothed
  over 0.3 m, from 1.2 m ahead of the spawn point to 125 m. Trot at 1 m/s, then a 1.5 m/s
  command at 4 s (rate-limited by the FSM at 1 m/s^2); the speed is taken over the last 10 s,
  on the bumps the whole time.
world: rough
world_params: {rough_seed: 7, rough_amplitude: 0.04}
duration: 20.0
events:
  - {t: 0.5, gait: trot}
  - {t: 1.0, cmd_vel: {vx: 1.0}}
  - {t: 4.0, cmd_vel: {vx: 1.5}}
checks:
  min_mean_vx: {limit: 1.35, from: 10.0, to: 20.0, note: "within 10 % of the command"}
  gait_at: {limit: trot, t: 19.5}
  max_abs_roll_deg: {limit: 10.0, from: 2.0, to: 20.0}
  max_abs_pitch_deg: {limit: 10.0, from: 2.0, to: 20.0}
  no_fall: true
