name: rough_flying_trot
description: >
  Flying trot over rough ground (not in the paper): the rough_trot heightfield (0-4 cm
  bumps). Trot at 1 m/s, flying trot requested at 4 s, a 2.5 m/s command at 6 s
  (rate-limited at 1 m/s^2, reached at about 7.5 s); speed and flight phases are taken over
  the last 8 s, on the bumps the whole time.
world: rough
world_params: {rough_seed: 7, rough_amplitude: 0.04}
duration: 20.0
events:
  - {t: 0.5, gait: trot}
  - {t: 1.0, cmd_vel: {vx: 1.0}}
  - {t: 4.0, gait: flying_trot}
  - {t: 6.0, cmd_vel: {vx: 2.5}}
checks:
  min_mean_vx: {limit: 2.25, from: 12.0, to: 20.0, note: "within 10 % of the command"}
  gait_at: {limit: flying_trot, t: 19.5}
  min_flight_phases: {limit: 8, from: 12.0, to: 20.0}
  max_abs_roll_deg: {limit: 10.0, from: 2.0, to: 20.0}
  no_fall: true
