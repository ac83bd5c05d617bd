cmake_minimum_required(VERSION 3.16)
project(scalf_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/FootContacts.msg"
  "msg/GaitRequest.msg"
  "msg/GaitState.msg"
  "msg/LegTargets.msg"
  "msg/TorsoState.msg"
  "msg/ForceDistribution.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
