# Foxglove bridge parameters (scalf_tools foxglove_bridge; scalf_tools.foxglove.bridge_core).
# ROS 2 parameter file (--params-file; scripts/foxglove_bridge.sh passes it). The node also
# reads this installed file for its defaults, so `ros2 run scalf_tools foxglove_bridge` alone
# serves the same. Layout for the Foxglove app: config/foxglove_layout.json (docs/foxglove.md).
/**:
  ros__parameters:
    host: 127.0.0.1          # interface the WebSocket server listens on; 0.0.0.0 = every one
                             # (the graph's data is then open to the network) [-]
    port: 8765               # WebSocket port; 0 = any free port (logged at start) [-]
    time_source: sim         # message log time: sim (newest /clock) or wall (receipt) [-]
    discovery_period: 1.0    # graph poll period for configured topics that appear [s wall]
    queue_depth: 100         # keep-last depth of every subscription [messages]
    default_max_rate: 30.0   # max_rate of a topic in `topics` without its own entry [Hz]

    # Topics served, each with its type as discovered in the graph (absent ones are picked
    # up when they appear). /robot_description and /tf_static are latched (transient local):
    # every message is served and handed again to each client that subscribes later.
    topics: [/robot_description, /tf, /tf_static, /joint_states, /odom, /cmd_vel,
             /gait_state, /torso_state, /foot_contacts, /force_distribution, /torso_wrench,
             /ground_truth/odom, /clock]

    # Most messages per second of message time served per topic (the header stamp, or
    # the log time for types without one), 0 = every message. The graph publishes the
    # control-rate topics at 100-500 Hz; 50 Hz is smooth in plots and the 3D view and
    # keeps the browser responsive. Keys: the topic name without the leading '/', with
    # '/' nested (max_rate.ground_truth.odom). Latched topics must be 0.
    max_rate:
      robot_description: 0.0
      tf: 50.0
      tf_static: 0.0
      joint_states: 50.0
      odom: 50.0
      cmd_vel: 50.0
      gait_state: 50.0
      torso_state: 50.0
      foot_contacts: 50.0
      force_distribution: 50.0
      torso_wrench: 50.0
      ground_truth:
        odom: 50.0
      clock: 10.0
