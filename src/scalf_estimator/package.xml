<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>scalf_estimator</name>
  <version>0.1.0</version>
  <description>Torso state estimator of the SCalf flying-trot stack: an 18-state linear Kalman
    filter (torso position and velocity, four foot positions) fusing IMU and leg kinematics,
    with contact trust, slip detection, IMU dropout handling and a virtual-slope terrain
    estimate (paper §2.3.5).</description>
  <maintainer email="dev@scalf.invalid">SCalf developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>scalf_description</exec_depend>
  <exec_depend>scalf_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
