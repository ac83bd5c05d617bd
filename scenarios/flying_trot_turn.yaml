name: flying_trot_turn
description: >
  Flying trot in turns (issue 21 item 6; not a paper experiment). Trot at 1 m/s, flying
  trot requested at 3 s, 2.5 m/s from 4 s (rate-limited at 1 m/s^2: reached at about
  5.5 s), a 0.3 rad/s left turn from 8 s, straight again from 15 s, a 0.3 rad/s right turn
  from 18 s; the lateral command is 0 throughout. The torso's mean lateral speed in the yaw
  frame (its sideslip) is taken over each turn once it has settled, and on the first
  straight. The gait is not checked: entering a turn rolls the torso by about the paper's
  theta_limr (0.026 rad), and the FSM may switch down to trot for a few seconds (over ROS,
  once, in the left turn; not in the harness); the sideslip must be small in either gait.
world: flat
duration: 26.0
events:
  - {t: 0.5, gait: trot}
  - {t: 1.0, cmd_vel: {vx: 1.0}}
  - {t: 3.0, gait: flying_trot}
  - {t: 4.0, cmd_vel: {vx: 2.5}, label: straight}
  - {t: 8.0, cmd_vel: {vx: 2.5, wz: 0.3}, label: left turn}
  - {t: 15.0, cmd_vel: {vx: 2.5}, label: straight}
  - {t: 18.0, cmd_vel: {vx: 2.5, wz: -0.3}, label: right turn}
checks:
  max_abs_mean_vy:straight: {limit: 0.05, from: 6.0, to: 8.0}
  max_abs_mean_vy:left: {limit: 0.05, from: 10.0, to: 15.0}
  max_abs_mean_vy:right: {limit: 0.05, from: 20.0, to: 26.0}
  min_mean_vx: {limit: 2.3, from: 6.0, to: 26.0}
  min_flight_phases: {limit: 25, from: 8.0, to: 26.0}
  no_fall: true
