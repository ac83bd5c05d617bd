name: transitions
description: >
  Paper §3.3, Fig. 11: trot -> flying trot -> trot on manual requests. Trot at 1 m/s, then
  2 m/s; flying trot is requested at 6 s (the FSM slows to its transition speed, 1.5 m/s,
  switches with the time accelerator, then follows the command again) and run at 3.2 m/s;
  at 16.5 s the command drops to 2 m/s and trot is requested at 17 s. The foot forces must
  show flight phases (all four feet unloaded) in flying trot and none in trot.
paper: {section: "§3.3", figure: "Fig. 11", claim: "stable flying trot at 3.2 m/s, flight phases in the foot forces"}
world: flat
duration: 23.0
events:
  - {t: 0.5, gait: trot}
  - {t: 1.0, cmd_vel: {vx: 1.0}}
  - {t: 3.0, cmd_vel: {vx: 2.0}}
  - {t: 6.0, gait: flying_trot}
  - {t: 9.0, cmd_vel: {vx: 3.2}}
  - {t: 16.5, cmd_vel: {vx: 2.0}}
  - {t: 17.0, gait: trot}
checks:
  gait_sequence: {limit: [stand, trot, flying_trot, trot]}
  max_flight_phases:trot: {limit: 0, from: 1.0, to: 6.0, note: none in trot}
  max_flight_phases:trot_again: {limit: 0, from: 20.0, to: 23.0, note: none in trot}
  min_flight_phases: {limit: 10, from: 12.5, to: 16.5}
  min_mean_vx: {limit: 3.0, paper: 3.2, from: 13.0, to: 16.5}
  gait_at: {limit: trot, t: 22.5}
  no_fall: true
