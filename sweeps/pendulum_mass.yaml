name: pendulum_mass
description: >
  The paper's pendulum impact (§3.2, 60 kg) with bob masses 40-120 kg, in flying trot in
  place: which impact does the robot survive, and how far does it roll?
scenario: ../scenarios/pendulum_impact.yaml
survival: no_fall
preconditions: [gait_at, min_impact_vy]
axes:
  - {name: pendulum_mass, set: world_params.pendulum_mass, range: {from: 40, to: 120, num: 9},
     unit: kg}
maps:
  - {x: pendulum_mass}
