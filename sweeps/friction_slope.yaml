name: friction_slope
description: >
  The 30 deg slope scenario (§3.3) over ground friction 0.4-1.0 and slope 0-30 deg in trot
  at 0.3 m/s. Survival: no fall and beyond the foot of the down ramp at the end (every
  check). The VMC's slope friction pyramid assumes its nominal mu (docs/architecture.md §5).
scenario: ../scenarios/slope_30deg.yaml
axes:
  - {name: friction, set: world_params.friction, range: {from: 0.4, to: 1.0, num: 5}}
  - {name: slope_deg, set: world_params.slope_deg, values: [0.0, 10.0, 20.0, 30.0], unit: deg}
maps:
  - {x: friction, y: slope_deg}
