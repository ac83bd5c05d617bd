name: showcase
description: >
  The demo (scripts/demo.sh): stand -> trot -> automatic flying trot -> a 60 kg pendulum
  strikes the running robot from the left -> back to trot. AUTO gait: the FSM trots once the
  command is above auto_stand_speed, switches to flying trot above auto_up_speed (1.8 m/s)
  after a steady trot, falls back to trot when the impact disturbs the attitude (safety) or
  the command drops below auto_down_speed (1.4 m/s). The pendulum hangs at x = 12.6 m, where
  the robot is about 0.4 s after the release.
paper: {section: "§2.3.4, §3.2", figure: "-", claim: "showcase, no paper figure"}
world: pendulum
world_params: {pendulum_mass: 60.0, pendulum_height: 1.4, pendulum_x: 12.6}
duration: 13.0
events:
  - {t: 0.5, gait: auto, label: auto gait}
  - {t: 0.5, cmd_vel: {vx: 1.0}, label: 1 m/s (trot)}
  - {t: 3.0, cmd_vel: {vx: 2.5}, label: 2.5 m/s (auto flying trot)}
  - {t: 7.6, release_pendulum: {}, label: pendulum released}
  - {t: 10.0, cmd_vel: {vx: 1.0}, label: 1 m/s (auto trot)}
checks:
  gait_sequence: {limit: [stand, trot, flying_trot, trot]}
  gait_at:release: {limit: flying_trot, note: the pendulum strikes during flying trot}
  gait_at:end: {limit: trot, t: 12.9}
  min_flight_phases: {limit: 5, from: 5.5, to: 7.6}
  no_fall: true
