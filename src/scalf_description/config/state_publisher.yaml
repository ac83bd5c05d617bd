# Parameters of the state publisher (`ros2 run scalf_description state_publisher`), the
# robot_state_publisher equivalent: /robot_description, /tf_static and /tf of the robot.
# Every key is a field of scalf_description.state_publisher_core.StatePublisherConfig (same
# defaults; the pure loader load_state_publisher_config() reads this file). The robot comes
# from robot.yaml (parameter robot_params_file). No controller reads what this node publishes.
/**:
  ros__parameters:
    odom_frame: "odom"            # world frame id, parent of the /odom pose (REP-105)
    base_frame: "base_link"       # torso frame id, the URDF's root link (REP-105)
    # the /ground_truth/odom torso pose as this child of odom_frame, for evaluation only
    ground_truth_frame: "ground_truth/base_link"  # /ground_truth/odom torso frame; "" = off
    # most /tf messages per stream (joints, odom, ground truth) [Hz, by the inputs' stamps]:
    # the first input of every 1 / publish_frequency window, the same tick for the three
    # streams; 0 = every input. robot_state_publisher's parameter of the same name defaults to
    # 20 Hz; 50 Hz shows a 2 Hz gait smoothly and costs a tenth of /tf at 500 Hz (docs/
    # benchmarks.md)
    publish_frequency: 50.0     # most /tf per stream [Hz, by stamp]; 0 = every input
