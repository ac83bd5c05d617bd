# SCalf-III robot parameters: the ONE robot parameter file of the stack.
# ROS 2 parameter file (nodes: --params-file); the pure loader is
# scalf_description.params.load_robot_params(). Frames, leg order and joint names follow
# docs/conventions.md. SI units. All arrays are flat (ROS parameters cannot nest lists).
# "paper" = Chen et al. 2019, A Trot and Flying Trot Control Method ... (SCalf-III).
# "chosen" = the paper is silent; the reason follows.
/**:
  ros__parameters:
    robot:
      name: "scalf3"
      gravity: 9.81           # chosen: standard g [m/s^2] (paper uses 9.8, §2.2.1)

      torso:
        # paper §2.1: robot mass about 300 kg; legs < 1/15 of the torso (§2.3.1).
        # 244 + 4 * 14 = 300 kg total; leg 14 kg < 244/15 = 16.3 kg.
        mass: 244.0
        # chosen: diagonal inertia about B of a uniform box of `size` (the paper says the
        # model has "the same size and inertia as the platform" (§3) but publishes none):
        # Ixx = m (b^2 + c^2) / 12, Iyy = m (a^2 + c^2) / 12, Izz = m (a^2 + b^2) / 12.
        inertia: [7.3281, 41.6833, 45.3515]
        # chosen: box length x width x height [m]; robot ~1.5 m long, 0.8 m wide (§2.1)
        # including legs and feet.
        size: [1.4, 0.52, 0.30]

      # Leg links, identical for the 4 legs (paper §2.1: "4 identically constructed legs").
      # com is in the link's own frame at its joint; y is OUTWARD (mirrored for right legs).
      # inertia is diagonal, about the link COM, in that frame.
      leg_links:
        hip:                  # roll link: carries the hip F/E cylinder, roll axis -> pitch joint
          mass: 4.0           # chosen: part of the 14 kg leg budget
          com: [0.0, 0.0225, 0.0]           # chosen: halfway along L0
          inertia: [0.012, 0.010, 0.012]    # chosen: ~0.1 m housing of 4 kg
        thigh:                # hip pitch joint -> knee, length L1
          mass: 6.0           # chosen: carries the knee cylinder
          com: [0.0, 0.0, -0.22545]         # chosen: mid-link, L1 / 2
          inertia: [0.1054, 0.1054, 0.0075] # chosen: solid rod r = 0.05 m, m (3r^2 + L1^2) / 12
        shank:                # knee -> foot centre, length L2, includes the foot
          mass: 4.0           # chosen: 3 kg rod + 1 kg foot
          com: [0.0, 0.0, -0.2530]          # chosen: (3 * L2/2 + 1 * L2) / 4
          inertia: [0.0735, 0.0735, 0.0030] # chosen: rod r = 0.04 m + 1 kg foot, parallel axis

      # Leg frame origins {O_i} on the hip A/A (roll) axis, body frame [m], order RF LF RH LH.
      # x, y chosen: 1.1 m hip spacing, 0.6 m hip track, so with the 1.4 m torso and feet at
      # +-(0.30 + L0) the robot is ~1.5 m long and ~0.8 m wide (paper §2.1).
      # z = foot_radius - stand_height - leg_stand_z = 0.04 - 0.81 + 0.71 = -0.06, so the
      # torso centre is at H_s = 0.81 m when the feet (sphere centres at z = L_s in {O_i})
      # touch flat ground (checked by the loader).
      hip_positions:
        rf: [0.55, -0.30, -0.06]
        lf: [0.55, 0.30, -0.06]
        rh: [-0.55, -0.30, -0.06]
        lh: [-0.55, 0.30, -0.06]

      L0: 0.045               # paper §2.1: roll axis -> hip pitch joint, lateral, outward
      L1: 0.4509              # paper §2.1: thigh
      L2: 0.4048              # paper §2.1: shank (knee -> foot centre)

      # Sign of the knee angle per leg (RF LF RH LH); selects the IK branch.
      # chosen: knees point towards the body centre (front knees backward, q_knee < 0;
      # hind knees forward, q_knee > 0), the BigDog / HyQ-like layout of hydraulic quadrupeds.
      knee_sign: [-1, -1, 1, 1]

      # Joint ranges [rad], per joint type; enforced in the sim.
      joint_limits:
        hip_roll: [-0.6, 0.6]   # chosen: +-34 deg, room for lateral recovery (§3.2)
        hip_pitch: [-1.4, 1.4]  # chosen: +-80 deg; a +-0.4 m foot stroke needs ~0.8 rad
        # |q_knee| range, sign from knee_sign. chosen: 0.1 keeps the leg off the straight-
        # knee singularity (reach 0.854 m); 2.6 allows a tucked swing leg (reach 0.23 m).
        knee: [0.1, 2.6]

      # Joint torque limits [N m], per joint type; enforced in the sim (ctrlrange + clamp).
      # chosen: peak foot force in flying trot ~2.5 x the weight share of a foot of the
      # stance pair, 2.5 * 300 * 9.81 / 2 = 3.7 kN. At the stand pose the knee is 0.238 m
      # off the hip-foot line (0.294 m at 0.09 m compression) -> 0.9-1.1 kN m at the knee;
      # a Raibert foot offset of 0.3 m -> 1.1 kN m at the hip pitch; lateral push-off
      # 0.3 * 3.7 kN over 0.71 m + 3.7 kN * L0 -> 0.95 kN m at the hip roll.
      # Plausibility: a 32 mm bore cylinder at 21 MPa (paper §2.1) gives 16.9 kN, on a
      # 70-85 mm lever 1.2-1.4 kN m.
      torque_limits:
        hip_roll: 1000.0
        hip_pitch: 1200.0
        knee: 1400.0

      # chosen: viscous friction of cylinder seals and valve leakage [N m s/rad]; small
      # against the controller's virtual dampers.
      joint_damping:
        hip_roll: 10.0
        hip_pitch: 10.0
        knee: 10.0
      # chosen: reflected inertia of piston, rod and oil column, ~3 kg on a 0.08 m lever,
      # plus margin [kg m^2].
      joint_armature:
        hip_roll: 0.05
        hip_pitch: 0.05
        knee: 0.05

      foot_radius: 0.04       # chosen: rubber foot sphere [m]
      # chosen: rubber on concrete ~0.8; paper §3.3: 30 deg slope needs mu > tan 30 = 0.58.
      friction: 0.8

      stand_height: 0.81      # H_s, paper Table 1 [m]: torso centre above flat ground
      leg_stand_z: -0.71      # L_s, paper Table 1 [m]: foot z in {O_i} when standing
      crouch_leg_z: -0.55     # chosen: foot z in {O_i} of the crouched spawn [m]

      # Home joint angles (stand pose), leg-major RF LF RH LH, (hip_roll, hip_pitch, knee):
      # IK of the foot at (0, +-L0, L_s) in {O_i}, i.e. directly below the hip pitch joint,
      # hip roll 0, knee branch from knee_sign (checked by the loader against the IK).
      home_q: [0.0, 0.556849058386654, -1.18630230124163,
               0.0, 0.556849058386654, -1.18630230124163,
               0.0, -0.556849058386654, 1.18630230124163,
               0.0, -0.556849058386654, 1.18630230124163]
