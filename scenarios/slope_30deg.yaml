name: slope_30deg
description: >
  Paper §3.3, Fig. 12: 30 deg slope up and down in trot with the terrain adaptation
  (§2.3.5: the planner pitches the torso with the virtual slope of the stance feet and
  offsets the swing). The slope world: flat run-in to x = 3 m, a 3 m ramp up (2.6 m run,
  1.5 m rise), a 2 m plateau, a 3 m ramp down ending at x = 10.2 m. Trot at 0.3 m/s (the
  robot climbs at about 0.2 m/s); it must end beyond x = 11 m, upright. At 0.6 m/s it
  stalls at the foot of the ramp and rolls over (in-process harness; 25 deg passes at
  0.6 m/s).
paper: {section: "§3.3", figure: "Fig. 12", claim: "30 deg slope up and down in trot"}
world: slope
world_params: {slope_deg: 30.0, friction: 0.8}
duration: 40.0
events:
  - {t: 0.5, gait: trot}
  - {t: 1.0, cmd_vel: {vx: 0.3}}
checks:
  min_final_x: {limit: 11.0, paper: 30 deg up and down,
                note: beyond the foot of the down ramp (x = 10.2 m)}
  no_fall: true
