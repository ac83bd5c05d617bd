<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>scalf_tools</name>
  <version>0.1.0</version>
  <description>Operator and developer tools of the SCalf stack: message self-test, recorder,
    replay, bag analysis, teleop and the Foxglove bridge.</description>
  <maintainer email="dev@scalf.invalid">SCalf developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>scalf_msgs</exec_depend>
  <exec_depend>scalf_description</exec_depend>
  <exec_depend>scalf_sim</exec_depend>
  <exec_depend>scalf_estimator</exec_depend>
  <exec_depend>scalf_vmc</exec_depend>
  <exec_depend>scalf_gait_fsm</exec_depend>
  <exec_depend>scalf_planner</exec_depend>
  <!-- recorder, replay, analysis -->
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- rosbags, mcap (and lz4, a rosbags dependency), foxglove-sdk and websockets (the
       Foxglove bridge and its client) have no rosdep keys: pinned in
       scripts/requirements.txt and installed by scripts/setup.sh -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
