name: ci_small
description: >
  The CI sweep (tests/integration/test_sweep.py): 4 points of push_trot, a weak and a
  strong push to the left and to the right.
scenario: ../scenarios/push_trot.yaml
survival: no_fall
preconditions: [min_impact_dv]
axes:
  - {name: force, set: events.push.force, values: [500, 3000]}
  - {name: direction_deg, set: events.push.direction_deg, values: [90, 270]}
maps:
  - {x: direction_deg, y: force}
