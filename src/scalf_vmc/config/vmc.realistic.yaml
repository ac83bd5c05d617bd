# The VMC on the sim's `realistic` robot (docs/sim_profiles.md), on top of vmc.yaml: the
# scenario runners pass it as a second --params-file with `--profile realistic`; by hand:
#   scripts/vmc.sh --params-file "$(ros2 pkg prefix scalf_vmc)/share/scalf_vmc/config/vmc.realistic.yaml"
# Its hydraulic joints follow a torque command through a lag (valves and oil column), so the
# VMC closes a torque loop on the measured joint effort (scalf_vmc/actuator_comp.py). The
# gains come from the actuators' class (a first-order lag of 14-47 ms, IIT DLS's HyQReal
# model), not from the simulator's value: docs/sim_profiles.md shows them from 8 to 47 ms.
# On the ideal robot (a perfect torque source) the same loop would be unstable (pole at -K),
# which is why vmc.yaml keeps it off.
/**:
  ros__parameters:
    vmc:
      # K_stance 2: a 15 ms lag acts as about 5 ms; K_swing 1.25, the middle (geometric) of
      # 0.75 (the 2.5 m/s trot fell on one seed of three) and 2.0 (the 3.5 m/s flying trot
      # fell short on two): docs/sim_profiles.md, "The torque loop".
      torque_loop_gain_stance: 2.0   # [-]
      torque_loop_gain_swing: 1.25   # [-]
