<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>scalf_vmc</name>
  <version>0.1.0</version>
  <description>SCalf-III stance and swing virtual model control (paper §2.3): torso virtual
    wrench (eq. 10), ProxSuite foot-force distribution QP (eq. 11), swing spring-damper
    (eq. 12-13); pure-Python core plus the vmc node.</description>
  <maintainer email="dev@scalf.invalid">SCalf developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_python</buildtool_depend>

  <exec_depend>scalf_description</exec_depend>
  <exec_depend>scalf_msgs</exec_depend>
  <!-- the /gait_state and /leg_targets converters live with their core types -->
  <exec_depend>scalf_gait_fsm</exec_depend>
  <exec_depend>scalf_planner</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- proxsuite (ProxQP) comes from PyPI (pip install proxsuite), no rosdep key. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
