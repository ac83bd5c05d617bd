<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>scalf_gait_fsm</name>
  <version>0.1.0</version>
  <description>Gait state machine of the SCalf stack: eq. 1 flight timing, time state machine
    merged with contact events, gain ramps, cmd_vel limiting and trot / flying-trot
    transitions (Chen et al. 2019, §2.2.1, §2.3.3, §2.3.4).</description>
  <maintainer email="dev@scalf.invalid">SCalf developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>scalf_msgs</exec_depend>
  <exec_depend>scalf_description</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
