cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

# The messages of ROS 2 Jazzy's tf2_msgs, field for field, so that the type on the wire is the
# real one (its services and action are not needed here)
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  "msg/TF2Error.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
