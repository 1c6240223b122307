# The tf2_msgs/TFMessage message alone, for a ROS 2 environment that has no tf2_msgs (the project's venv of ROS
# wheels, where the package is not installable). Same package, type and definition as ROS 2 Jazzy's tf2_msgs, so the
# DDS type name (tf2_msgs::msg::dds_::TFMessage_) and the type hash are the upstream ones and every TF consumer
# (RViz, Foxglove, tf2 listeners) reads our /tf and /tf_static. tools/setup.sh builds it only where no tf2_msgs is
# installed, so it never shadows a system one (docs/robot.md).
cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
