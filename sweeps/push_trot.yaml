name: push_trot
description: >
  Lateral push survival in trot at 1 m/s: a 0.2 s push of 1000-3000 N in 8 directions
  (world frame, 0 deg = forward +x, 90 deg = left +y) at 4 times within one stride
  (phase 0-0.75 of 1/f after t = 3 s).
scenario: ../scenarios/push_trot.yaml
survival: no_fall
preconditions: [min_impact_dv]
axes:
  - {name: force, set: events.push.force, values: [1000, 2000, 3000], unit: N}
  - {name: direction_deg, set: events.push.direction_deg, range: {from: 0, to: 315, num: 8},
     unit: deg}
  - {name: phase, set: events.push.phase, values: [0.0, 0.25, 0.5, 0.75],
     unit: stride}
maps:
  - {x: direction_deg, y: force}
  - {x: phase, y: force}
