name: push_flying_trot
description: >
  A horizontal push on the torso during a 2.5 m/s flying trot on flat ground (not a paper
  experiment; the base scenario of sweeps/push_flying_trot.yaml). Trot at 0.5 s, 1 m/s from
  1 s, flying trot requested at 4 s (after the FSM's 2 s steady-trot window; it switches at
  about 4.4 s), 2.5 m/s from 4.5 s (rate-limited at 1 m/s^2, reached at about 6 s), a
  2000 N push to the left (+y, world frame) for 0.2 s at 6.5 s, 3 s to recover. Survival:
  no fall (the FSM may drop to trot on the disturbed attitude; that is its safety
  switch-down, not a failure).
world: flat
duration: 9.5
events:
  - {t: 0.5, gait: trot}
  - {t: 1.0, cmd_vel: {vx: 1.0}}
  - {t: 4.0, gait: flying_trot}
  - {t: 4.5, cmd_vel: {vx: 2.5}}
  - {t: 6.5, push: {force: [0.0, 2000.0, 0.0]}, label: push}
checks:
  gait_at: {limit: flying_trot, note: the push comes during flying trot}
  min_impact_dv: {limit: 0.1, within: 1.0, note: the stimulus - the push changed the speed}
  no_fall: true
