name: push_trot
description: >
  A horizontal push on the torso during a 1 m/s trot on flat ground (not a paper
  experiment; the base scenario of sweeps/push_trot.yaml). Trot at 0.5 s, 1 m/s from 1 s
  (rate-limited at 1 m/s^2), a 2000 N push to the left (+y, world frame) for the sim's
  disturbance_duration (0.2 s) at 3 s, 3 s to recover. Survival: no fall. The stimulus
  check makes sure the push moved the robot.
world: flat
duration: 6.0
events:
  - {t: 0.5, gait: trot}
  - {t: 1.0, cmd_vel: {vx: 1.0}}
  - {t: 3.0, push: {force: [0.0, 2000.0, 0.0]}, label: push}
checks:
  min_impact_dv: {limit: 0.1, within: 1.0, note: the stimulus - the push changed the speed}
  no_fall: true
