<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>scalf_sim</name>
  <version>0.1.0</version>
  <description>MuJoCo model and worlds of SCalf-III and the simulation bridge node.</description>
  <maintainer email="dev@scalf.invalid">SCalf developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>scalf_msgs</exec_depend>
  <exec_depend>scalf_description</exec_depend>
  <!-- mujoco comes from PyPI (scripts/requirements.txt); no rosdep key exists for it. -->
  <exec_depend>python3-numpy</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
